#pragma once

#include <chrono>
#include <memory>
#include <string>
#include <utility>

#include "common/dds/checked_type.hpp"
#include "common/dds/endpoint_core.hpp"
#include "common/dds/participant.hpp"
#include "common/dds/qos.hpp"
#include "common/result.hpp"

namespace rgbd::dds {

// RAII writer of one topic. PubSubType is a fastddsgen type support class
// (rgbd_msg::RgbdFramePubSubType, ...); its `type` is the sample type.
template <typename PubSubType>
class Publisher {
 public:
  using Sample = typename PubSubType::type;

  // Creates the topic's DataWriter with `qos`. Start-up thread.
  static Result<std::unique_ptr<Publisher>> create(Participant& participant,
                                                   const std::string& topic, const TopicQos& qos) {
    auto core =
        detail::WriterCore::create(participant, topic, new detail::CheckedType<PubSubType>(), qos);
    if (!core) return Result<std::unique_ptr<Publisher>>::failure(core.error());
    return Result<std::unique_ptr<Publisher>>(
        std::unique_ptr<Publisher>(new Publisher(std::move(core.value()))));
  }

  // Sends one sample; for reliable QoS may block up to qos.max_blocking
  // while the readers' histories are full. Any thread.
  Status publish(const Sample& sample) { return core_->write(&sample); }
  // Blocks until at least `count` subscribers matched; false on timeout. Any thread.
  bool wait_for_matched(size_t count, std::chrono::milliseconds timeout) const {
    return core_->wait_for_matched(count, timeout);
  }
  // Subscribers matched now. Any thread.
  size_t matched_count() const { return core_->matched_count(); }
  // Blocks until reliable subscribers acknowledged everything sent. Any thread.
  Status wait_for_acknowledgments(std::chrono::milliseconds timeout) {
    return core_->wait_for_acknowledgments(timeout);
  }

 private:
  explicit Publisher(std::unique_ptr<detail::WriterCore> core) : core_(std::move(core)) {}
  std::unique_ptr<detail::WriterCore> core_;
};

}  // namespace rgbd::dds
