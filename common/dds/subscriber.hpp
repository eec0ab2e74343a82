#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <utility>

#include "common/bounded_queue.hpp"
#include "common/dds/checked_type.hpp"
#include "common/dds/endpoint_core.hpp"
#include "common/dds/participant.hpp"
#include "common/dds/qos.hpp"
#include "common/result.hpp"
#include "common/thread_annotations.hpp"

namespace rgbd::dds {

// Wakes one consumer thread that reads several subscribers: every
// subscriber attached to it raises it on each sample it queues. The consumer
// waits for the signal, then takes everything from every subscriber: one
// wake-up per batch instead of one per sample and topic. No DDS.
class SampleSignal {
 public:
  // Listener threads (and attach()).
  void raise() {
    {
      MutexLock lock(mutex_);
      if (raised_) return;  // the consumer has not looked yet: no second wake-up
      raised_ = true;
    }
    ready_.notify_one();
  }
  // True once raised since the last call (and lowers it), false at the
  // deadline. One consumer thread.
  bool wait_until(std::chrono::steady_clock::time_point deadline) {
    MutexLock lock(mutex_);
    while (!raised_)
      if (ready_.wait_until(mutex_, deadline) == std::cv_status::timeout) break;
    const bool raised = raised_;
    raised_ = false;
    return raised;
  }
  // Whether it was raised since the last call, lowering it; never waits.
  bool lower() {
    MutexLock lock(mutex_);
    const bool raised = raised_;
    raised_ = false;
    return raised;
  }

 private:
  Mutex mutex_;
  ConditionVariable ready_;
  bool raised_ GUARDED_BY(mutex_) = false;
};

struct SubscriberCounters {
  uint64_t received = 0;  // valid samples taken from DDS
  uint64_t dropped = 0;   // kLive only: taken but pushed out of a full queue
  uint64_t lost = 0;      // DDS-reported gaps (best-effort samples never seen)
};

// RAII reader of one topic. The DDS listener only takes samples and pushes
// them into a queue; the consumer calls take(). kLive keeps `queue_capacity`
// samples and drops the oldest (counted). Every other QoS never drops and
// never blocks the listener: a listener that waits for the consumer can
// deadlock Fast DDS, which delivers in-process samples (and a transient-local
// history) from inside the writer's or the reader-creating thread. Bounding
// a reliable stream is the writer's business (flow control / KEEP_ALL limits).
template <typename PubSubType>
class Subscriber {
 public:
  using Sample = typename PubSubType::type;

  // Creates the topic's DataReader with `qos`. Start-up thread.
  static Result<std::unique_ptr<Subscriber>> create(Participant& participant,
                                                    const std::string& topic, const TopicQos& qos,
                                                    size_t queue_capacity = 8) {
    return create_impl(participant, topic, qos, queue_capacity, nullptr);
  }

  // The same on a content-filtered view of `topic`: only samples passing
  // `filter` are taken (and counted in counters().received); a writer in
  // another process then sends this reader nothing else. Start-up thread.
  static Result<std::unique_ptr<Subscriber>> create_filtered(Participant& participant,
                                                             const std::string& topic,
                                                             const TopicQos& qos,
                                                             const ContentFilter& filter,
                                                             size_t queue_capacity = 8) {
    return create_impl(participant, topic, qos, queue_capacity, &filter);
  }

  ~Subscriber() {
    close();
    core_.reset();  // no callback may run once the queue goes
  }
  Subscriber(const Subscriber&) = delete;
  Subscriber& operator=(const Subscriber&) = delete;

  // The next sample, waiting up to `timeout` (0: never waits, no system
  // call when none is queued); nullopt on timeout or after close(). Consumer
  // thread (any one thread at a time is simplest; several are safe).
  std::optional<Sample> take(std::chrono::milliseconds timeout) {
    {
      MutexLock lock(mutex_);
      if (available_ == 0 && timeout.count() > 0) {
        const auto deadline = std::chrono::steady_clock::now() + timeout;
        while (available_ == 0 && !closed_)
          if (ready_.wait_until(mutex_, deadline) == std::cv_status::timeout) break;
      }
      if (available_ == 0) return std::nullopt;
      --available_;
    }
    return queue_.pop();  // never blocks: one is reserved
  }

  // From now on every queued sample also raises `signal` (which must outlive
  // this subscriber, or be detached with nullptr first); raises it at once
  // when samples are already waiting. Consumer thread.
  void attach(SampleSignal* signal) {
    signal_.store(signal);
    bool waiting = false;
    {
      MutexLock lock(mutex_);
      waiting = available_ > 0;
    }
    if (signal != nullptr && waiting) signal->raise();
  }

  // Wakes take() for good; later samples are discarded. Any thread.
  void close() {
    {
      MutexLock lock(mutex_);
      closed_ = true;
    }
    queue_.close();
    ready_.notify_all();
  }

  // Blocks until at least `count` publishers matched; false on timeout. Any thread.
  bool wait_for_matched(size_t count, std::chrono::milliseconds timeout) const {
    return core_->wait_for_matched(count, timeout);
  }
  // Publishers matched now. Any thread.
  size_t matched_count() const { return core_->matched_count(); }
  // Writers whose liveliness holds now, and how many times one lost it
  // (topics with TopicQos::liveliness; a writer's death shows here within
  // the lease). Any thread.
  size_t alive_writers() const { return core_->alive_writers(); }
  uint64_t liveliness_lost() const { return core_->liveliness_lost(); }
  // Samples received, dropped from the queue, and lost in DDS. Any thread.
  SubscriberCounters counters() const {
    SubscriberCounters c;
    c.received = core_->received();
    c.dropped = dropped_.load();
    c.lost = core_->lost();
    return c;
  }

 private:
  Subscriber(const TopicQos& qos, size_t capacity)
      : live_(qos.kind == QosKind::kLive),
        queue_(!live_ ? std::numeric_limits<size_t>::max() : (capacity == 0 ? 1 : capacity)) {}

  static Result<std::unique_ptr<Subscriber>> create_impl(Participant& participant,
                                                         const std::string& topic,
                                                         const TopicQos& qos, size_t queue_capacity,
                                                         const ContentFilter* filter) {
    std::unique_ptr<Subscriber> sub(new Subscriber(qos, queue_capacity));
    Subscriber* self = sub.get();
    detail::ReaderSink sink;
    sink.accept = [self](void* sample) { self->accept(std::move(*static_cast<Sample*>(sample))); };
    auto core = detail::ReaderCore::create(
        participant, topic, new detail::CheckedType<PubSubType>(), qos, std::move(sink), filter);
    if (!core) return Result<std::unique_ptr<Subscriber>>::failure(core.error());
    sub->core_ = std::move(core.value());
    return Result<std::unique_ptr<Subscriber>>(std::move(sub));
  }

  // DDS listener thread only.
  void accept(Sample&& sample) {
    if (live_) {
      MutexLock lock(mutex_);
      if (closed_) return;
      if (queue_.push_drop_oldest(std::move(sample)) > 0) {
        ++dropped_;
      } else {
        ++available_;
      }
    } else {
      // Unbounded for these QoS: push() returns at once.
      if (!queue_.push(std::move(sample))) return;  // closed
      MutexLock lock(mutex_);
      ++available_;
    }
    ready_.notify_one();
    if (SampleSignal* signal = signal_.load()) signal->raise();
  }

  const bool live_;
  BoundedQueue<Sample> queue_;
  Mutex mutex_;
  ConditionVariable ready_;
  size_t available_ GUARDED_BY(mutex_) = 0;  // queued samples no take() has claimed
  bool closed_ GUARDED_BY(mutex_) = false;
  std::atomic<uint64_t> dropped_{0};
  std::atomic<SampleSignal*> signal_{nullptr};
  std::unique_ptr<detail::ReaderCore> core_;  // last: destroyed first
};

}  // namespace rgbd::dds
