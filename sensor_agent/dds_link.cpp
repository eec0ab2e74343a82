#include "sensor_agent/dds_link.hpp"

#include <algorithm>
#include <chrono>
#include <random>
#include <utility>

#include "common/dds/frame_messages.hpp"
#include "common/dds/participant.hpp"
#include "common/dds/publisher.hpp"
#include "common/dds/subscriber.hpp"
#include "common/dds/topics.hpp"
#include "rgbd_msg/rgbd_framePubSubTypes.h"
#include "rgbd_msg/rgbd_statusPubSubTypes.h"

namespace rgbd::agent {

namespace {

// Random, non-zero: two runs of an agent never share one.
uint64_t new_stream_id() {
  std::random_device device;
  std::mt19937_64 engine(
      (uint64_t{device()} << 32) ^ device() ^
      static_cast<uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count()));
  uint64_t id = 0;
  while (id == 0) id = engine();
  return id;
}

using FramePublisher = dds::Publisher<rgbd_msg::RgbdFramePubSubType>;
using EndPublisher = dds::Publisher<rgbd_msg::EndOfStreamPubSubType>;
using StatusPublisher = dds::Publisher<rgbd_msg::ProcessStatusPubSubType>;
using AckSubscriber = dds::Subscriber<rgbd_msg::FrameAckPubSubType>;

class DdsLink : public FrameLink {
 public:
  bool wait_for_subscriber(std::chrono::milliseconds timeout) override {
    return frames_->wait_for_matched(1, timeout);
  }
  size_t subscribers() const override { return frames_->matched_count(); }

  Status send(const codec::EncodedFrame& frame) override {
    rgbd_msg::RgbdFrame msg = dds::to_msg(frame);
    msg.stream_id(stream_id_);
    return frames_->publish(msg);
  }

  std::optional<FrameAckInfo> next_ack(std::chrono::milliseconds timeout) override {
    if (!acks_) return std::nullopt;
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    std::optional<rgbd_msg::FrameAck> msg;
    // The latched ack of an earlier run (this agent restarted) is not ours.
    while (!msg || msg->stream_id() != stream_id_) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      msg = acks_->take(std::max(left, std::chrono::milliseconds(0)));
      if (!msg) return std::nullopt;
      if (msg->stream_id() != stream_id_) ++foreign_acks_;
    }
    FrameAckInfo ack;
    ack.seq = msg->seq();
    ack.frames_consumed = msg->frames_consumed();
    ack.accepted = msg->accepted();
    return ack;
  }

  Status send_status(const ProcessStatusRecord& status) override {
    return status_->publish(dds::to_msg(status));
  }

  Status send_end_of_stream(uint64_t frame_count, uint64_t last_seq) override {
    rgbd_msg::EndOfStream end;
    end.frame_count(frame_count);
    end.last_seq(last_seq);
    end.stream_id(stream_id_);
    return end_->publish(end);
  }

  Status flush(std::chrono::milliseconds timeout) override {
    // The end of stream and the last status count too: a process that exits
    // right after writing them would otherwise take them along.
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    const auto left = [&] {
      return std::max(std::chrono::duration_cast<std::chrono::milliseconds>(
                          deadline - std::chrono::steady_clock::now()),
                      std::chrono::milliseconds(100));
    };
    if (Status s = frames_->wait_for_acknowledgments(timeout); !s) return s;
    if (Status s = end_->wait_for_acknowledgments(left()); !s)
      return Status::failure("end of stream: " + s.error());
    if (Status s = status_->wait_for_acknowledgments(left()); !s)
      return Status::failure("status: " + s.error());
    return Status::success();
  }

  std::string describe() const override { return description_; }

  uint64_t stream_id_ = 0;
  uint64_t foreign_acks_ = 0;

  std::unique_ptr<dds::Participant> participant_;
  std::unique_ptr<FramePublisher> frames_;
  std::unique_ptr<EndPublisher> end_;
  std::unique_ptr<StatusPublisher> status_;
  std::unique_ptr<AckSubscriber> acks_;
  std::string description_;
};

}  // namespace

Result<std::unique_ptr<FrameLink>> create_dds_link(const DdsLinkOptions& options) {
  using R = Result<std::unique_ptr<FrameLink>>;
  auto link = std::make_unique<DdsLink>();
  dds::ParticipantOptions participant_options;
  participant_options.test_loss_percent = options.test_loss_percent;
  auto participant =
      dds::Participant::create(options.xml, options.profile, options.domain, participant_options);
  if (!participant)
    return R::failure("DDS participant (profile '" + options.profile + "' of '" + options.xml +
                      "', domain " + std::to_string(options.domain) + "): " + participant.error());
  link->participant_ = std::move(participant.value());
  dds::Participant& p = *link->participant_;

  const dds::TopicQos frame_qos = (options.replay ? dds::TopicQos::replay(options.replay_depth)
                                                  : dds::TopicQos::live(options.live_depth))
                                      .with_liveliness(dds::kFramesLiveliness);
  auto frames = FramePublisher::create(p, dds::kTopicFrames, frame_qos);
  if (!frames) return R::failure(std::string(dds::kTopicFrames) + ": " + frames.error());
  link->frames_ = std::move(frames.value());
  auto end = EndPublisher::create(p, dds::kTopicEndOfStream, dds::TopicQos::latched(1));
  if (!end) return R::failure(std::string(dds::kTopicEndOfStream) + ": " + end.error());
  link->end_ = std::move(end.value());
  auto status = StatusPublisher::create(p, dds::kTopicAgentStatus, dds::TopicQos::status());
  if (!status) return R::failure(std::string(dds::kTopicAgentStatus) + ": " + status.error());
  link->status_ = std::move(status.value());
  if (options.acks) {
    auto acks = AckSubscriber::create(p, dds::kTopicFrameAck, dds::TopicQos::status());
    if (!acks) return R::failure(std::string(dds::kTopicFrameAck) + ": " + acks.error());
    link->acks_ = std::move(acks.value());
  }
  link->stream_id_ = new_stream_id();
  link->description_ = "DDS domain " + std::to_string(options.domain) + ", profile '" +
                       options.profile + "' (" + options.xml + "), " + dds::kTopicFrames + " " +
                       (options.replay ? "replay (reliable)" : "live (best effort)") +
                       (options.acks ? ", acks on " + std::string(dds::kTopicFrameAck) : "");
  return std::unique_ptr<FrameLink>(std::move(link));
}

}  // namespace rgbd::agent
