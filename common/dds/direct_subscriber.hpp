#pragma once

#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <utility>

#include "common/dds/checked_type.hpp"
#include "common/dds/endpoint_core.hpp"
#include "common/dds/participant.hpp"
#include "common/dds/qos.hpp"
#include "common/dds/subscriber.hpp"
#include "common/result.hpp"

namespace rgbd::dds {

// RAII reader of one topic that hands each sample straight to `handler` in
// the DDS listener thread: no queue and no consumer thread. For
// request/reply, where the hand-over from listener to consumer thread is a
// thread wake-up per sample, and on this 2-core VM the wake-ups are most of
// a round trip (map_query_benchmark). The handler runs for one sample at a
// time, must return quickly, may publish, and must never wait for a thread
// that may itself be inside DDS (the deadlock Subscriber's comment
// describes). No callback runs once the destructor returned.
template <typename PubSubType>
class DirectSubscriber {
 public:
  using Sample = typename PubSubType::type;
  using Handler = std::function<void(Sample&& sample)>;

  // Creates the topic's DataReader with `qos`, on a content-filtered view
  // of `topic` when `filter` is given. Start-up thread; `handler` may run
  // before this returns (a transient-local history, an in-process writer).
  static Result<std::unique_ptr<DirectSubscriber>> create(Participant& participant,
                                                          const std::string& topic,
                                                          const TopicQos& qos, Handler handler,
                                                          const ContentFilter* filter = nullptr) {
    using R = Result<std::unique_ptr<DirectSubscriber>>;
    if (!handler) return R::failure("a direct subscriber of " + topic + " needs a handler");
    std::unique_ptr<DirectSubscriber> sub(new DirectSubscriber(std::move(handler)));
    DirectSubscriber* self = sub.get();
    detail::ReaderSink sink;
    sink.accept = [self](void* sample) {
      self->handler_(std::move(*static_cast<Sample*>(sample)));
    };
    auto core = detail::ReaderCore::create(
        participant, topic, new detail::CheckedType<PubSubType>(), qos, std::move(sink), filter);
    if (!core) return R::failure(core.error());
    sub->core_ = std::move(core.value());
    return R(std::move(sub));
  }

  ~DirectSubscriber() { core_.reset(); }  // waits for a handler in flight
  DirectSubscriber(const DirectSubscriber&) = delete;
  DirectSubscriber& operator=(const DirectSubscriber&) = delete;

  // Blocks until at least `count` publishers matched; false on timeout. Any thread.
  bool wait_for_matched(size_t count, std::chrono::milliseconds timeout) const {
    return core_->wait_for_matched(count, timeout);
  }
  size_t matched_count() const { return core_->matched_count(); }
  // received: samples handed to the handler; lost: DDS-reported gaps.
  SubscriberCounters counters() const {
    SubscriberCounters c;
    c.received = core_->received();
    c.lost = core_->lost();
    return c;
  }

 private:
  explicit DirectSubscriber(Handler handler) : handler_(std::move(handler)) {}

  const Handler handler_;
  std::unique_ptr<detail::ReaderCore> core_;  // last: destroyed first
};

}  // namespace rgbd::dds
