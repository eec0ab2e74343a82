// The agent's loop without DDS: a scripted source and an in-memory link.
// Numbering, bad-frame counting, the reliable window, recorded pacing,
// looping, the end-of-stream handshake and the failure messages.
#include "sensor_agent/agent_runner.hpp"

#include <atomic>
#include <chrono>
#include <deque>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "common/codecs/encoded_frame.hpp"
#include "sensor_agent/frame_producer.hpp"

namespace rgbd::agent {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

constexpr int kWidth = 64;
constexpr int kHeight = 48;

CameraIntrinsics small_camera() {
  CameraIntrinsics c;
  c.width = kWidth;
  c.height = kHeight;
  c.fx = c.fy = 50.0;
  c.cx = 31.5;
  c.cy = 23.5;
  c.depth_units_per_metre = 1000.0;
  return c;
}

// A frame whose content depends on `index` only.
RgbdFrame make_frame(uint64_t index, int64_t stamp_ns) {
  RgbdFrame f;
  f.sequence = index;
  f.stamp_ns = stamp_ns;
  f.depth_stamp_ns = stamp_ns + 1000;
  f.color = cv::Mat(kHeight, kWidth, CV_8UC3);
  f.depth = cv::Mat(kHeight, kWidth, CV_16UC1);
  cv::RNG rng(index + 1);
  rng.fill(f.color, cv::RNG::UNIFORM, 0, 255);
  rng.fill(f.depth, cv::RNG::UNIFORM, 0, 4000);
  f.depth_units_per_metre = 1000.0;
  return f;
}

// Plays a script: a stamp (ns) is a good frame, a text a bad frame.
struct Step {
  int64_t stamp_ns = 0;
  std::string bad;
};

class ScriptedSource : public FrameSource {
 public:
  explicit ScriptedSource(std::vector<Step> steps) : steps_(std::move(steps)) {}
  SourceItem next() override {
    if (next_ >= steps_.size()) return SourceItem::end();
    const Step& s = steps_[next_++];
    if (!s.bad.empty()) return SourceItem::bad(s.bad);
    return SourceItem::of(make_frame(next_ - 1, s.stamp_ns));
  }
  const CameraIntrinsics& camera() const override { return camera_; }
  std::optional<size_t> size_hint() const override { return steps_.size(); }
  std::string describe() const override { return "scripted"; }

 private:
  std::vector<Step> steps_;
  size_t next_ = 0;
  CameraIntrinsics camera_ = small_camera();
};

std::vector<Step> good_steps(size_t n, int64_t period_ns = 33'333'333) {
  std::vector<Step> steps;
  for (size_t i = 0; i < n; ++i) steps.push_back({1'000'000'000 + int64_t(i) * period_ns, {}});
  return steps;
}

std::unique_ptr<FrameProducer> producer_for(std::vector<Step> steps, bool loop = false) {
  codec::FrameEncoding encoding;
  encoding.depth_codec = codec::DepthCodec::kRvl;
  auto open = [steps]() -> Result<std::unique_ptr<FrameSource>> {
    return std::unique_ptr<FrameSource>(std::make_unique<ScriptedSource>(steps));
  };
  return make_encoding_producer(open, std::make_unique<ScriptedSource>(steps), encoding, "test_cam",
                                loop);
}

// An in-memory link. Acks, when enabled, come from a slow consumer: it
// finishes with the oldest unacknowledged frame only while the agent waits
// (a poll with no timeout finds nothing new).
class FakeLink : public FrameLink {
 public:
  bool subscriber = true;
  bool acking = false;
  std::deque<FrameAckInfo> injected_acks;  // delivered before the consumer's own
  std::vector<codec::EncodedFrame> frames;
  std::vector<Clock::time_point> sent_at;
  std::vector<ProcessStatusRecord> statuses;
  uint64_t acked = 0;  // frames the consumer acknowledged
  uint64_t max_in_flight = 0;
  int end_calls = 0;
  uint64_t end_count = 0;
  uint64_t end_last_seq = 0;
  int flushes = 0;

  bool wait_for_subscriber(std::chrono::milliseconds) override { return subscriber; }
  size_t subscribers() const override { return subscriber ? 1 : 0; }
  Status send(const codec::EncodedFrame& frame) override {
    const uint64_t in_flight = frames.size() - acked + 1;
    if (in_flight > max_in_flight) max_in_flight = in_flight;
    frames.push_back(frame);
    sent_at.push_back(Clock::now());
    return Status::success();
  }
  std::optional<FrameAckInfo> next_ack(std::chrono::milliseconds timeout) override {
    if (!injected_acks.empty()) {
      FrameAckInfo a = injected_acks.front();
      injected_acks.pop_front();
      return a;
    }
    if (!acking || timeout.count() == 0 || acked >= frames.size()) return std::nullopt;
    FrameAckInfo a;
    a.seq = frames[acked].sequence;
    a.frames_consumed = ++acked;
    return a;
  }
  Status send_status(const ProcessStatusRecord& status) override {
    statuses.push_back(status);
    return Status::success();
  }
  Status send_end_of_stream(uint64_t frame_count, uint64_t last_seq) override {
    ++end_calls;
    end_count = frame_count;
    end_last_seq = last_seq;
    return Status::success();
  }
  Status flush(std::chrono::milliseconds) override {
    ++flushes;
    return Status::success();
  }
  std::string describe() const override { return "fake"; }
};

AgentRunner::Options fast_options(Pace pace) {
  AgentRunner::Options o;
  o.pace = pace;
  o.ack_timeout = 500ms;
  o.match_timeout = 200ms;
  o.finish_timeout = 200ms;
  return o;
}

TEST(AgentRunner, NumbersFramesWithoutGapsAndCountsBadOnesByReason) {
  std::vector<Step> steps = {
      {1'000'000'000, {}},
      {0, "colour frame 1305031102.175304 has no depth frame within the pairing window"},
      {1'066'666'666, {}},
      {0, "cannot read colour image '/data/rgb/1.png'"},
      {0, "colour frame 1305031102.243211 has no depth frame within the pairing window"},
      {1'133'333'333, {}},
  };
  auto producer = producer_for(steps);
  FakeLink link;
  AgentRunner runner(fast_options(Pace::kMax), *producer, link, nullptr, nullptr);
  ASSERT_TRUE(runner.run().ok());

  const AgentStats& s = runner.stats();
  EXPECT_EQ(s.frames_read, 6u);
  EXPECT_EQ(s.frames_sent, 3u);
  EXPECT_EQ(s.frames_bad, 3u);
  EXPECT_EQ(s.bad_by_reason.at("unpaired frame"), 2u);
  EXPECT_EQ(s.bad_by_reason.at("unreadable frame"), 1u);
  EXPECT_EQ(s.stop_reason, "end of the source");
  ASSERT_EQ(link.frames.size(), 3u);
  for (uint64_t i = 0; i < 3; ++i) {
    const codec::EncodedFrame& f = link.frames[i];
    EXPECT_EQ(f.sequence, i);
    EXPECT_EQ(f.camera_id, "test_cam");
    EXPECT_EQ(f.depth_codec, codec::DepthCodec::kRvl);
    EXPECT_GT(f.sharpness, 0.0f);
    auto decoded = codec::decode_frame(f);
    ASSERT_TRUE(decoded.ok()) << decoded.error();
    // The SLAM server's blur gate reads the agent's score from the frame.
    EXPECT_EQ(decoded->sharpness, f.sharpness);
    // Depth is lossless: exactly the source's (script step 0, 2, 5).
    const RgbdFrame original = make_frame(i == 0 ? 0 : (i == 1 ? 2 : 5), f.stamp_ns);
    EXPECT_EQ(cv::countNonZero(decoded->depth != original.depth), 0) << "frame " << i;
  }
  EXPECT_EQ(link.frames[1].stamp_ns, 1'066'666'666);
  EXPECT_EQ(link.end_calls, 1);
  EXPECT_EQ(link.end_count, 3u);
  EXPECT_EQ(link.end_last_seq, 2u);
  EXPECT_EQ(link.flushes, 1);
  ASSERT_FALSE(link.statuses.empty());
  const ProcessStatusRecord& last = link.statuses.back();
  EXPECT_EQ(last.process, "sensor_agent");
  EXPECT_EQ(last.frames_in, 6u);
  EXPECT_EQ(last.frames_out, 3u);
  EXPECT_EQ(last.rejected_total(), 3u);
  EXPECT_GT(s.cpu_s, 0.0);
  EXPECT_GT(s.color_bytes, 0u);
  EXPECT_NE(runner.summary().find("bad (unpaired frame): 2"), std::string::npos)
      << runner.summary();
}

TEST(AgentRunner, ReliablePaceKeepsAtMostTheWindowInFlight) {
  auto producer = producer_for(good_steps(20));
  FakeLink link;
  link.acking = true;
  AgentRunner::Options o = fast_options(Pace::kReliable);
  o.ack_window = 3;
  AgentRunner runner(o, *producer, link, nullptr, nullptr);
  ASSERT_TRUE(runner.run().ok());
  EXPECT_EQ(link.frames.size(), 20u);
  EXPECT_EQ(link.max_in_flight, 3u);
  // The end goes out once the consumer has finished with the last frame.
  EXPECT_EQ(link.acked, 20u);
  EXPECT_EQ(link.end_count, 20u);
  EXPECT_EQ(link.end_last_seq, 19u);
}

TEST(AgentRunner, ReliablePaceFailsClearlyWithoutAcks) {
  auto producer = producer_for(good_steps(10));
  FakeLink link;
  AgentRunner::Options o = fast_options(Pace::kReliable);
  o.ack_window = 4;
  o.ack_timeout = 300ms;
  AgentRunner runner(o, *producer, link, nullptr, nullptr);
  const auto start = Clock::now();
  Status s = runner.run();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().find("rgbd/frame_ack"), std::string::npos) << s.error();
  EXPECT_LT(Clock::now() - start, 5s);
  EXPECT_EQ(link.frames.size(), 4u);
  EXPECT_EQ(link.end_calls, 1);  // the receiver still learns where the stream ended
}

TEST(AgentRunner, IgnoresAcksForFramesNotSentYet) {
  auto producer = producer_for(good_steps(6));
  FakeLink link;
  link.acking = true;
  FrameAckInfo stale;
  stale.seq = 500;  // the newest ack of an earlier run, replayed to a late joiner
  link.injected_acks.push_back(stale);
  AgentRunner::Options o = fast_options(Pace::kReliable);
  o.ack_window = 1;
  AgentRunner runner(o, *producer, link, nullptr, nullptr);
  ASSERT_TRUE(runner.run().ok());
  EXPECT_EQ(runner.stats().stale_acks, 1u);
  EXPECT_EQ(link.max_in_flight, 1u);
  EXPECT_EQ(link.frames.size(), 6u);
}

// A consumer at the camera's rate that acknowledges each frame at once, is
// gone for frames [dies_at, returns_at) (killed, restarted), then acks again.
class DyingConsumerLink : public FakeLink {
 public:
  uint64_t dies_at = 0;
  uint64_t returns_at = 0;
  std::optional<FrameAckInfo> next_ack(std::chrono::milliseconds) override {
    while (acked < frames.size()) {
      const uint64_t seq = frames[acked++].sequence;
      if (seq >= dies_at && seq < returns_at) continue;
      FrameAckInfo a;
      a.seq = seq;
      a.frames_consumed = acked;
      return a;
    }
    return std::nullopt;
  }
};

TEST(AgentRunner, RecordedPaceGoesOnWithoutTheConsumerAndCountsWhatItNeverAcknowledged) {
  // 20 ms a frame: the consumer is silent for 2.3 s, beyond the 2 s after
  // which the agent reports it gone.
  auto producer = producer_for(good_steps(150, 20'000'000));
  DyingConsumerLink link;
  link.dies_at = 20;
  link.returns_at = 135;
  AgentRunner runner(fast_options(Pace::kRecorded), *producer, link, nullptr, nullptr);
  const auto start = Clock::now();
  ASSERT_TRUE(runner.run().ok());
  // Camera rate held: no wait for the absent consumer (150 frames, 3 s).
  EXPECT_LT(Clock::now() - start, 4500ms);
  const AgentStats& s = runner.stats();
  EXPECT_EQ(s.frames_sent, 150u);
  EXPECT_EQ(s.frames_acked, 20u + 15u);
  EXPECT_EQ(s.frames_unacked(), 115u);
  EXPECT_EQ(s.consumer_silences, 1u);
  EXPECT_NE(runner.summary().find("acknowledged by a consumer: 35 of 150 sent, unacknowledged 115"),
            std::string::npos)
      << runner.summary();
  EXPECT_NE(runner.summary().find("frames_unacked=115"), std::string::npos) << runner.summary();
}

TEST(AgentRunner, RecordedPaceFollowsTheStamps) {
  constexpr int64_t kPeriodNs = 50'000'000;
  auto producer = producer_for(good_steps(6, kPeriodNs));
  FakeLink link;
  AgentRunner runner(fast_options(Pace::kRecorded), *producer, link, nullptr, nullptr);
  ASSERT_TRUE(runner.run().ok());
  ASSERT_EQ(link.sent_at.size(), 6u);
  for (size_t i = 1; i < link.sent_at.size(); ++i) {
    const double offset_ms =
        std::chrono::duration<double, std::milli>(link.sent_at[i] - link.sent_at[0]).count();
    // Never early; late only by scheduling noise.
    EXPECT_GE(offset_ms, i * 50.0 - 1.0) << "frame " << i;
    EXPECT_LT(offset_ms, i * 50.0 + 40.0) << "frame " << i;
  }
}

TEST(AgentRunner, LoopKeepsStampsRisingUntilMaxFrames) {
  auto producer = producer_for(good_steps(3), /*loop=*/true);
  FakeLink link;
  AgentRunner::Options o = fast_options(Pace::kMax);
  o.max_frames = 8;
  AgentRunner runner(o, *producer, link, nullptr, nullptr);
  ASSERT_TRUE(runner.run().ok());
  ASSERT_EQ(link.frames.size(), 8u);
  EXPECT_EQ(runner.stats().stop_reason, "max_frames reached");
  for (size_t i = 0; i < link.frames.size(); ++i) {
    EXPECT_EQ(link.frames[i].sequence, i);
    if (i > 0) {
      // One frame period apart, across the pass boundaries as well.
      EXPECT_EQ(link.frames[i].stamp_ns - link.frames[i - 1].stamp_ns, 33'333'333) << i;
    }
  }
}

TEST(AgentRunner, StopRequestEndsCleanlyWithTheEndOfStream) {
  auto producer = producer_for(good_steps(5));
  FakeLink link;
  std::atomic<bool> stop{true};
  AgentRunner runner(fast_options(Pace::kMax), *producer, link, nullptr, &stop);
  ASSERT_TRUE(runner.run().ok());
  EXPECT_EQ(link.frames.size(), 0u);
  EXPECT_EQ(runner.stats().stop_reason, "stopped by signal");
  EXPECT_EQ(link.end_calls, 1);
  EXPECT_FALSE(link.statuses.empty());
}

TEST(AgentRunner, FailsWhenNoSubscriberMatches) {
  auto producer = producer_for(good_steps(5));
  FakeLink link;
  link.subscriber = false;
  AgentRunner runner(fast_options(Pace::kMax), *producer, link, nullptr, nullptr);
  Status s = runner.run();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().find("no subscriber"), std::string::npos) << s.error();
  EXPECT_EQ(link.frames.size(), 0u);
}

TEST(AgentRunner, LiveQosDoesNotWaitForASubscriber) {
  auto producer = producer_for(good_steps(4));
  FakeLink link;
  link.subscriber = false;
  AgentRunner::Options o = fast_options(Pace::kMax);
  o.replay = false;
  AgentRunner runner(o, *producer, link, nullptr, nullptr);
  ASSERT_TRUE(runner.run().ok());
  EXPECT_EQ(link.frames.size(), 4u);
  // Best effort: no frame to wait for, but the end of stream must get out.
  EXPECT_EQ(link.flushes, 1);
}

TEST(AgentRunner, OptionsFollowTheConfigurationAndALiveDeviceSetsThePace) {
  AgentConfig c;
  c.source = "tum:/data";
  c.ack_window = 7;
  c.ack_timeout_s = 2.5;
  c.match_timeout_s = 0;
  AgentRunner::Options o = AgentRunner::options_from(c);
  EXPECT_EQ(o.pace, Pace::kRecorded);
  EXPECT_TRUE(o.replay);
  EXPECT_EQ(o.ack_window, 7);
  EXPECT_EQ(o.ack_timeout, 2500ms);
  EXPECT_EQ(o.match_timeout, 0ms);
  c.source = "openni2";
  o = AgentRunner::options_from(c);
  EXPECT_EQ(o.pace, Pace::kMax);  // the device is the clock
  EXPECT_FALSE(o.replay);
  c.pace = "reliable";
  o = AgentRunner::options_from(c);
  EXPECT_EQ(o.pace, Pace::kReliable);
  EXPECT_TRUE(o.replay);
}

TEST(BadFrameReason, GroupsMessagesThatDifferOnlyInStampsOrPaths) {
  EXPECT_EQ(bad_frame_reason("depth frame at 1234 us has no colour frame within 20 ms"),
            "unpaired frame");
  EXPECT_EQ(bad_frame_reason("no frame from the device within 1000 ms"), "source timeout");
  EXPECT_EQ(bad_frame_reason("cannot read 16-bit depth image '/x/1.png'"), "unreadable frame");
  EXPECT_EQ(bad_frame_reason("encode failed: depth: too big"), "encode failed");
  EXPECT_EQ(bad_frame_reason("damaged record: bad checksum at 77"), "damaged record");
  EXPECT_EQ(bad_frame_reason("something odd at 12 and 345"),
            bad_frame_reason("something odd at 9 and 1"));
}

}  // namespace
}  // namespace rgbd::agent
