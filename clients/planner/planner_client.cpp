#include "clients/planner/planner_client.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <future>
#include <map>
#include <mutex>
#include <set>
#include <thread>
#include <utility>

#include "common/dds/direct_subscriber.hpp"
#include "common/dds/map_query_messages.hpp"
#include "common/dds/participant.hpp"
#include "common/dds/publisher.hpp"
#include "common/dds/topics.hpp"
#include "rgbd_msg/rgbd_mapPubSubTypes.h"

namespace rgbd::planner {

namespace {

using namespace std::chrono_literals;

std::string default_client_id() {
  char host[256] = {};
  if (gethostname(host, sizeof host - 1) != 0) host[0] = '\0';
  return std::string(host) + "/" + std::to_string(::getpid());
}

}  // namespace

struct PlannerClient::Impl {
  using RequestPub = dds::Publisher<rgbd_msg::MapRequestPubSubType>;
  using ReplySub = dds::DirectSubscriber<rgbd_msg::MapReplyPubSubType>;

  ClientOptions options;
  std::unique_ptr<dds::Participant> participant;
  std::unique_ptr<RequestPub> requests;
  std::unique_ptr<ReplySub> replies;
  std::atomic<uint64_t> next_id{1};
  std::atomic<int64_t> timeout_ms{2000};

  mutable std::mutex mutex;
  std::condition_variable slot_freed;                            // counters.in_flight went down
  std::map<uint64_t, std::promise<rgbd_msg::MapReply>> pending;  // guarded by mutex
  std::set<uint64_t> late_probes;  // probes given up on (guarded by mutex): not stray
  ClientCounters counters;         // guarded by mutex

  // Our replies (every client's without filter_replies), in the DDS
  // listener thread: each goes to its waiting caller, whose thread is the
  // only one woken.
  void dispatch(rgbd_msg::MapReply&& reply) {
    std::lock_guard<std::mutex> lock(mutex);
    ++counters.replies_taken;
    if (reply.client_id() != options.client_id) {
      ++counters.foreign_replies;
      return;
    }
    auto it = pending.find(reply.request_id());
    if (it == pending.end()) {
      if (late_probes.erase(reply.request_id()) == 0) ++counters.stray_replies;
      return;
    }
    it->second.set_value(std::move(reply));
    pending.erase(it);
  }

  // Claims one of the max_in_flight slots, waiting for one until
  // `deadline`; `counted`: a caller's request (waits and refusals count),
  // not a probe. Any thread, without `mutex` held.
  bool acquire_slot(std::chrono::steady_clock::time_point deadline, bool counted) {
    std::unique_lock<std::mutex> lock(mutex);
    const auto free = [&] { return counters.in_flight < options.max_in_flight; };
    if (!free()) {
      if (counted) ++counters.in_flight_waits;
      if (!slot_freed.wait_until(lock, deadline, free)) {
        if (counted) ++counters.in_flight_rejected;
        return false;
      }
    }
    ++counters.in_flight;
    counters.max_in_flight_seen = std::max(counters.max_in_flight_seen, counters.in_flight);
    return true;
  }

  // Holds a slot from acquire_slot() until the reply came or was given up.
  class Slot {
   public:
    explicit Slot(Impl* impl) : impl_(impl) {}
    ~Slot() {
      {
        std::lock_guard<std::mutex> lock(impl_->mutex);
        --impl_->counters.in_flight;
      }
      impl_->slot_freed.notify_one();
    }
    Slot(const Slot&) = delete;
    Slot& operator=(const Slot&) = delete;

   private:
    Impl* impl_;
  };

  Result<rgbd_msg::MapReply> call(rgbd_msg::MapRequest request) {
    using R = Result<rgbd_msg::MapReply>;
    // The timeout covers the wait for a slot too: the caller's budget.
    const auto timeout = std::chrono::milliseconds(timeout_ms.load());
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    if (!acquire_slot(deadline, true)) {
      return R::failure(
          "too many map requests in flight: " + std::to_string(options.max_in_flight) +
          " awaited their replies and none came within " + std::to_string(timeout.count()) +
          " ms; not sent");
    }
    const Slot slot(this);
    const uint64_t id = next_id++;
    request.client_id(options.client_id);
    request.request_id(id);
    const rgbd_msg::MapQueryType request_type = request.type();
    std::future<rgbd_msg::MapReply> answer;
    {
      std::lock_guard<std::mutex> lock(mutex);
      answer = pending[id].get_future();
      ++counters.requests;
    }
    if (Status sent = requests->publish(request); !sent) {
      std::lock_guard<std::mutex> lock(mutex);
      pending.erase(id);
      return R::failure("map request not sent: " + sent.error());
    }
    if (answer.wait_until(deadline) != std::future_status::ready) {
      std::lock_guard<std::mutex> lock(mutex);
      // The reply may have arrived just now; then it is ours after all.
      if (answer.wait_for(0ms) != std::future_status::ready) {
        pending.erase(id);
        ++counters.timeouts;
        return R::failure("no reply from the map server within " + std::to_string(timeout.count()) +
                          " ms");
      }
    }
    rgbd_msg::MapReply reply = answer.get();
    std::lock_guard<std::mutex> lock(mutex);
    ++counters.replies;
    // A server answering the wrong question would otherwise pass for an
    // empty answer (an unset points list, a zero box).
    if (reply.type() != request_type) {
      ++counters.mismatched;
      return R::failure("reply of type " + std::to_string(static_cast<int>(reply.type())) +
                        " to a request of type " + std::to_string(static_cast<int>(request_type)));
    }
    if (!reply.ok()) {
      ++counters.errors;
      return R::failure("map server refused the request: " + reply.error());
    }
    return reply;
  }

  // Whether the server answers a one-point query (the cheapest it answers,
  // in its DDS thread) within `timeout`. Not a
  // query of the caller's: only `probes` counts it, and a late answer is
  // dropped quietly.
  bool probe(std::chrono::milliseconds timeout) {
    if (!acquire_slot(std::chrono::steady_clock::now() + timeout, false)) return false;
    const Slot slot(this);
    PointsQuery origin;
    origin.points = {Eigen::Vector3d::Zero()};
    rgbd_msg::MapRequest request = dds::to_msg(origin);
    const uint64_t id = next_id++;
    request.client_id(options.client_id);
    request.request_id(id);
    std::future<rgbd_msg::MapReply> answer;
    {
      std::lock_guard<std::mutex> lock(mutex);
      answer = pending[id].get_future();
    }
    if (Status sent = requests->publish(request); !sent) {
      {
        std::lock_guard<std::mutex> lock(mutex);
        pending.erase(id);
      }
      std::this_thread::sleep_for(std::min<std::chrono::milliseconds>(timeout, 50ms));
      return false;
    }
    {
      std::lock_guard<std::mutex> lock(mutex);
      ++counters.probes;
    }
    if (answer.wait_for(timeout) == std::future_status::ready) return true;
    std::lock_guard<std::mutex> lock(mutex);
    if (answer.wait_for(0ms) == std::future_status::ready) return true;
    pending.erase(id);
    late_probes.insert(id);
    return false;
  }

  // One query: its request, the reply, the answer decoded.
  template <typename Answer>
  Result<Answer> ask(rgbd_msg::MapRequest request) {
    auto reply = call(std::move(request));
    if (!reply) return Result<Answer>::failure(reply.error());
    Answer answer;
    if (Status s = dds::from_msg(std::move(*reply), &answer); !s) {
      std::lock_guard<std::mutex> lock(mutex);
      ++counters.errors;
      return Result<Answer>::failure(s.error());
    }
    return answer;
  }
};

PlannerClient::PlannerClient() : impl_(std::make_unique<Impl>()) {}

PlannerClient::~PlannerClient() {
  impl_->replies.reset();  // no reply is dispatched into what goes next
}

Result<std::unique_ptr<PlannerClient>> PlannerClient::connect(const ClientOptions& options) {
  using R = Result<std::unique_ptr<PlannerClient>>;
  if (options.timeout <= 0ms) return R::failure("timeout must be > 0");
  if (options.max_in_flight == 0) return R::failure("max_in_flight must be > 0");
  std::unique_ptr<PlannerClient> client(new PlannerClient());
  Impl& c = *client->impl_;
  c.options = options;
  if (c.options.client_id.empty()) c.options.client_id = default_client_id();
  if (c.options.filter_replies && c.options.client_id.find('\'') != std::string::npos)
    return R::failure("client_id must not contain ' (it is the reply filter's string literal): " +
                      c.options.client_id);
  c.timeout_ms = options.timeout.count();
  auto participant = dds::Participant::create(options.dds_xml, options.dds_profile, options.domain);
  if (!participant) return R::failure(participant.error());
  c.participant = std::move(participant.value());
  auto requests =
      Impl::RequestPub::create(*c.participant, dds::kTopicMapRequest, dds::TopicQos::service());
  if (!requests) return R::failure(requests.error());
  c.requests = std::move(requests.value());
  const auto dispatch = [&c](rgbd_msg::MapReply&& reply) { c.dispatch(std::move(reply)); };
  auto replies = [&] {
    if (!c.options.filter_replies)
      return Impl::ReplySub::create(*c.participant, dds::kTopicMapReply, dds::TopicQos::service(),
                                    dispatch);
    // client_id is MapReply's first member; the id becomes a string
    // literal, which has no escape for '.
    dds::ContentFilter own;
    own.expression = "client_id = %0";
    own.parameters = {"'" + c.options.client_id + "'"};
    return Impl::ReplySub::create(*c.participant, dds::kTopicMapReply, dds::TopicQos::service(),
                                  dispatch, &own);
  }();
  if (!replies) return R::failure(replies.error());
  c.replies = std::move(replies.value());
  return R(std::move(client));
}

bool PlannerClient::wait_for_server(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  const auto left = [&] {
    const auto l = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    return l > 0ms ? l : 0ms;
  };
  if (!impl_->requests->wait_for_matched(1, timeout)) return false;
  if (!impl_->replies->wait_for_matched(1, left())) return false;
  // Both of our endpoints matched, but the server's reply writer may not
  // have discovered our reply reader yet: a reply it sent before that would
  // never arrive (volatile), and the first query would time out. So ask
  // until one answer comes back.
  while (left() > 0ms) {
    if (impl_->probe(std::min<std::chrono::milliseconds>(left(), 250ms))) return true;
  }
  return false;
}

Result<PointsAnswer> PlannerClient::query_points(const PointsQuery& query) const {
  auto answer = impl_->ask<PointsAnswer>(dds::to_msg(query));
  if (answer && answer->points.size() != query.points.size()) {
    return Result<PointsAnswer>::failure("reply has " + std::to_string(answer->points.size()) +
                                         " points for " + std::to_string(query.points.size()) +
                                         " asked");
  }
  return answer;
}

Result<RayAnswer> PlannerClient::cast_ray(const RayQuery& query) const {
  return impl_->ask<RayAnswer>(dds::to_msg(query));
}

Result<BoxAnswer> PlannerClient::query_box(const BoxQuery& query) const {
  return impl_->ask<BoxAnswer>(dds::to_msg(query));
}

Result<ElevationAnswer> PlannerClient::elevation_grid(const ElevationQuery& query) const {
  return impl_->ask<ElevationAnswer>(dds::to_msg(query));
}

Result<StepHeightAnswer> PlannerClient::step_height(const StepHeightQuery& query) const {
  return impl_->ask<StepHeightAnswer>(dds::to_msg(query));
}

Result<MapBytes> PlannerClient::map_bytes(MapFormat format) const {
  auto answer = impl_->ask<MapBytes>(dds::map_bytes_request(format));
  if (answer && answer->format != format)
    return Result<MapBytes>::failure(std::string("reply holds the ") + to_string(answer->format) +
                                     " format, asked for " + to_string(format));
  return answer;
}

Result<MapSummary> PlannerClient::summary() const {
  return impl_->ask<MapSummary>(dds::summary_request());
}

Result<std::string> PlannerClient::save(const std::string& name) const {
  auto reply = impl_->call(dds::save_request(name));
  if (!reply) return Result<std::string>::failure(reply.error());
  return reply->saved_path();
}

const std::string& PlannerClient::client_id() const {
  return impl_->options.client_id;
}

ClientCounters PlannerClient::counters() const {
  const uint64_t lost = impl_->replies->counters().lost;
  std::lock_guard<std::mutex> lock(impl_->mutex);
  ClientCounters c = impl_->counters;
  c.replies_lost = lost;
  return c;
}

void PlannerClient::set_timeout(std::chrono::milliseconds timeout) {
  impl_->timeout_ms = timeout.count();
}

}  // namespace rgbd::planner
