#pragma once

// Type-erased DDS endpoints behind the templated Publisher/Subscriber, so
// that the Fast DDS entity headers (heavy to compile) stay in one .cpp.

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "common/dds/qos.hpp"
#include "common/result.hpp"

namespace eprosima::fastdds::dds {
class TopicDataType;
}

namespace rgbd::dds {

class Participant;

namespace detail {

class WriterImpl;
class ReaderImpl;

// One DataWriter on one topic.
class WriterCore {
 public:
  // Takes ownership of `type` (a new PubSubType). Start-up thread.
  static Result<std::unique_ptr<WriterCore>> create(Participant& participant,
                                                    const std::string& topic,
                                                    eprosima::fastdds::dds::TopicDataType* type,
                                                    const TopicQos& qos);
  ~WriterCore();
  // Serializes and sends `sample` (of the topic's type). Any thread.
  Status write(const void* sample);
  // Blocks until at least `count` readers matched. Any thread.
  bool wait_for_matched(size_t count, std::chrono::milliseconds timeout) const;
  // Readers matched now. Any thread.
  size_t matched_count() const;
  // Blocks until every matched reliable reader acknowledged. Any thread.
  Status wait_for_acknowledgments(std::chrono::milliseconds timeout);

 private:
  explicit WriterCore(std::unique_ptr<WriterImpl> impl);
  std::unique_ptr<WriterImpl> impl_;
};

// Where a ReaderCore hands its samples: called from the DDS listener thread,
// never concurrently. For reliable QoS it may block while the consumer's
// queue is full; that stalls this reader's DDS delivery, the writer's
// history fills and its write() blocks: back-pressure without loss.
struct ReaderSink {
  // Moves the sample out of `sample` (of the topic's type).
  std::function<void(void* sample)> accept;
};

// One DataReader on one topic; the listener only takes and hands on.
class ReaderCore {
 public:
  // Takes ownership of `type` (a new PubSubType). With `filter`, the reader
  // is on a content-filtered topic over `topic`. Start-up thread.
  static Result<std::unique_ptr<ReaderCore>> create(Participant& participant,
                                                    const std::string& topic,
                                                    eprosima::fastdds::dds::TopicDataType* type,
                                                    const TopicQos& qos, ReaderSink sink,
                                                    const ContentFilter* filter = nullptr);
  ~ReaderCore();
  // Blocks until at least `count` writers matched. Any thread.
  bool wait_for_matched(size_t count, std::chrono::milliseconds timeout) const;
  // Writers matched now. Any thread.
  size_t matched_count() const;
  // Valid samples taken from DDS so far. Any thread.
  uint64_t received() const;
  // Samples DDS reports lost (gaps in best-effort streams). Any thread.
  uint64_t lost() const;
  // Writers alive now, and how often one was declared not alive (its
  // liveliness lease passed), for topics with TopicQos::liveliness.
  size_t alive_writers() const;
  uint64_t liveliness_lost() const;

 private:
  explicit ReaderCore(std::unique_ptr<ReaderImpl> impl);
  std::unique_ptr<ReaderImpl> impl_;
};

}  // namespace detail
}  // namespace rgbd::dds
