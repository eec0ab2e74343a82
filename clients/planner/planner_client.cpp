#include "clients/planner/planner_client.hpp"

#include <unistd.h>

#include <atomic>
#include <future>
#include <map>
#include <mutex>
#include <thread>
#include <utility>

#include "common/dds/participant.hpp"
#include "common/dds/publisher.hpp"
#include "common/dds/subscriber.hpp"
#include "common/dds/topics.hpp"
#include "rgbd_msg/rgbd_mapPubSubTypes.h"

namespace rgbd::planner {

namespace {

using namespace std::chrono_literals;

rgbd_msg::Vec3 to_vec(const Eigen::Vector3d& v) {
  rgbd_msg::Vec3 m;
  m.x(v.x());
  m.y(v.y());
  m.z(v.z());
  return m;
}

Eigen::Vector3d from_vec(const rgbd_msg::Vec3& m) {
  return {m.x(), m.y(), m.z()};
}

Occupancy from_msg(rgbd_msg::Occupancy o) {
  switch (o) {
    case rgbd_msg::OCCUPANCY_FREE:
      return Occupancy::kFree;
    case rgbd_msg::OCCUPANCY_OCCUPIED:
      return Occupancy::kOccupied;
    default:
      return Occupancy::kUnknown;
  }
}

Versions versions_of(const rgbd_msg::MapReply& r) {
  return {r.map_version(), r.graph_version(), r.resolution()};
}

std::string default_client_id() {
  char host[256] = {};
  if (gethostname(host, sizeof host - 1) != 0) host[0] = '\0';
  return std::string(host) + "/" + std::to_string(::getpid());
}

}  // namespace

const char* to_string(Occupancy occupancy) {
  switch (occupancy) {
    case Occupancy::kUnknown:
      return "unknown";
    case Occupancy::kFree:
      return "free";
    case Occupancy::kOccupied:
      return "occupied";
  }
  return "?";
}

struct PlannerClient::Impl {
  using RequestPub = dds::Publisher<rgbd_msg::MapRequestPubSubType>;
  using ReplySub = dds::Subscriber<rgbd_msg::MapReplyPubSubType>;

  ClientOptions options;
  std::unique_ptr<dds::Participant> participant;
  std::unique_ptr<RequestPub> requests;
  std::unique_ptr<ReplySub> replies;
  std::thread dispatcher;
  std::atomic<bool> stop{false};
  std::atomic<uint64_t> next_id{1};
  std::atomic<int64_t> timeout_ms{2000};

  mutable std::mutex mutex;
  std::map<uint64_t, std::promise<rgbd_msg::MapReply>> pending;  // guarded by mutex
  ClientCounters counters;                                       // guarded by mutex

  // Replies to every client arrive here; ours go to their waiting caller.
  void dispatch() {
    while (!stop) {
      auto reply = replies->take(50ms);
      if (!reply || reply->client_id() != options.client_id) continue;
      std::lock_guard<std::mutex> lock(mutex);
      auto it = pending.find(reply->request_id());
      if (it == pending.end()) {
        ++counters.stray_replies;
        continue;
      }
      it->second.set_value(std::move(*reply));
      pending.erase(it);
    }
  }

  Result<rgbd_msg::MapReply> call(rgbd_msg::MapRequest request) {
    using R = Result<rgbd_msg::MapReply>;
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
    const auto timeout = std::chrono::milliseconds(timeout_ms.load());
    if (answer.wait_for(timeout) != std::future_status::ready) {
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
};

PlannerClient::PlannerClient() : impl_(std::make_unique<Impl>()) {}

PlannerClient::~PlannerClient() {
  impl_->stop = true;
  if (impl_->dispatcher.joinable()) impl_->dispatcher.join();
}

Result<std::unique_ptr<PlannerClient>> PlannerClient::connect(const ClientOptions& options) {
  using R = Result<std::unique_ptr<PlannerClient>>;
  if (options.timeout <= 0ms) return R::failure("timeout must be > 0");
  std::unique_ptr<PlannerClient> client(new PlannerClient());
  Impl& c = *client->impl_;
  c.options = options;
  if (c.options.client_id.empty()) c.options.client_id = default_client_id();
  c.timeout_ms = options.timeout.count();
  auto participant = dds::Participant::create(options.dds_xml, options.dds_profile, options.domain);
  if (!participant) return R::failure(participant.error());
  c.participant = std::move(participant.value());
  auto requests =
      Impl::RequestPub::create(*c.participant, dds::kTopicMapRequest, dds::TopicQos::service());
  if (!requests) return R::failure(requests.error());
  c.requests = std::move(requests.value());
  auto replies =
      Impl::ReplySub::create(*c.participant, dds::kTopicMapReply, dds::TopicQos::service());
  if (!replies) return R::failure(replies.error());
  c.replies = std::move(replies.value());
  c.dispatcher = std::thread([&c] { c.dispatch(); });
  return R(std::move(client));
}

bool PlannerClient::wait_for_server(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  if (!impl_->requests->wait_for_matched(1, timeout)) return false;
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
      deadline - std::chrono::steady_clock::now());
  return impl_->replies->wait_for_matched(1, left > 0ms ? left : 0ms);
}

Result<PointsAnswer> PlannerClient::occupancy(const std::vector<Eigen::Vector3d>& points) {
  rgbd_msg::MapRequest request;
  request.type(rgbd_msg::MAP_QUERY_POINTS);
  request.points().reserve(points.size());
  for (const auto& p : points) request.points().push_back(to_vec(p));
  auto reply = impl_->call(std::move(request));
  if (!reply) return Result<PointsAnswer>::failure(reply.error());
  if (reply->points().size() != points.size()) {
    return Result<PointsAnswer>::failure("reply has " + std::to_string(reply->points().size()) +
                                         " points for " + std::to_string(points.size()) + " asked");
  }
  PointsAnswer answer;
  answer.versions = versions_of(*reply);
  answer.points.reserve(points.size());
  for (const auto& p : reply->points())
    answer.points.push_back({from_msg(p.state()), p.probability()});
  return answer;
}

Result<RayAnswer> PlannerClient::cast_ray(const Eigen::Vector3d& origin,
                                          const Eigen::Vector3d& direction, double max_range) {
  rgbd_msg::MapRequest request;
  request.type(rgbd_msg::MAP_QUERY_RAY);
  request.origin(to_vec(origin));
  request.direction(to_vec(direction));
  request.max_range(max_range);
  auto reply = impl_->call(std::move(request));
  if (!reply) return Result<RayAnswer>::failure(reply.error());
  RayAnswer answer;
  answer.versions = versions_of(*reply);
  answer.result = from_msg(reply->ray_result());
  answer.end = from_vec(reply->ray_end());
  answer.distance = reply->ray_distance();
  return answer;
}

Result<BoxAnswer> PlannerClient::box(const Eigen::Vector3d& min, const Eigen::Vector3d& max,
                                     bool with_centres, uint32_t max_centres) {
  rgbd_msg::MapRequest request;
  request.type(rgbd_msg::MAP_QUERY_BOX);
  request.box_min(to_vec(min));
  request.box_max(to_vec(max));
  request.include_voxels(with_centres);
  request.max_voxels(max_centres);
  auto reply = impl_->call(std::move(request));
  if (!reply) return Result<BoxAnswer>::failure(reply.error());
  BoxAnswer answer;
  answer.versions = versions_of(*reply);
  answer.occupied = reply->occupied();
  answer.free = reply->free();
  answer.unknown = reply->unknown();
  answer.truncated = reply->voxels_truncated();
  answer.occupied_centres.reserve(reply->voxels().size());
  for (const auto& v : reply->voxels()) answer.occupied_centres.push_back(from_vec(v));
  return answer;
}

Result<ElevationAnswer> PlannerClient::elevation(const Eigen::Vector3d& min,
                                                 const Eigen::Vector3d& max, double cell_size) {
  rgbd_msg::MapRequest request;
  request.type(rgbd_msg::MAP_QUERY_ELEVATION);
  request.box_min(to_vec(min));
  request.box_max(to_vec(max));
  request.cell_size(cell_size);
  auto reply = impl_->call(std::move(request));
  if (!reply) return Result<ElevationAnswer>::failure(reply.error());
  const size_t cells = static_cast<size_t>(reply->grid_cols()) * reply->grid_rows();
  if (reply->elevation().size() != cells || reply->unknown_cells().size() != cells) {
    return Result<ElevationAnswer>::failure("elevation reply does not match its grid size");
  }
  ElevationAnswer answer;
  answer.versions = versions_of(*reply);
  answer.cols = reply->grid_cols();
  answer.rows = reply->grid_rows();
  answer.origin_x = reply->grid_origin_x();
  answer.origin_y = reply->grid_origin_y();
  answer.cell_size = reply->grid_cell_size();
  answer.height = reply->elevation();
  answer.unknown = reply->unknown_cells();
  return answer;
}

Result<std::string> PlannerClient::full_map() {
  rgbd_msg::MapRequest request;
  request.type(rgbd_msg::MAP_QUERY_FULL_MAP);
  auto reply = impl_->call(std::move(request));
  if (!reply) return Result<std::string>::failure(reply.error());
  return std::string(reply->octomap().begin(), reply->octomap().end());
}

Result<StatsAnswer> PlannerClient::stats() {
  rgbd_msg::MapRequest request;
  request.type(rgbd_msg::MAP_QUERY_STATS);
  auto reply = impl_->call(std::move(request));
  if (!reply) return Result<StatsAnswer>::failure(reply.error());
  StatsAnswer answer;
  answer.versions = versions_of(*reply);
  answer.keyframes = reply->keyframes();
  answer.nodes = reply->nodes();
  answer.memory_bytes = reply->memory_bytes();
  answer.reintegrations = reply->reintegrations();
  return answer;
}

Result<std::string> PlannerClient::save(const std::string& path) {
  rgbd_msg::MapRequest request;
  request.type(rgbd_msg::MAP_QUERY_SAVE);
  request.path(path);
  auto reply = impl_->call(std::move(request));
  if (!reply) return Result<std::string>::failure(reply.error());
  return reply->saved_path();
}

const std::string& PlannerClient::client_id() const {
  return impl_->options.client_id;
}

ClientCounters PlannerClient::counters() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->counters;
}

void PlannerClient::set_timeout(std::chrono::milliseconds timeout) {
  impl_->timeout_ms = timeout.count();
}

}  // namespace rgbd::planner
