// The sensor_agent process streaming to a subscriber in this test over DDS
// (private domain, deploy/dds/one_host.xml): the TUM window with reliable
// pacing (the test acknowledges every frame as slam_server would), the real
// Kinect recording, a recording replayed byte for byte, and a clean stop on
// SIGINT.
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "common/codecs/encoded_frame.hpp"
#include "common/dds/frame_messages.hpp"
#include "common/dds/participant.hpp"
#include "common/dds/publisher.hpp"
#include "common/dds/subscriber.hpp"
#include "common/dds/topics.hpp"
#include "common/sources/tum_folder_source.hpp"
#include "rgbd_msg/rgbd_framePubSubTypes.h"
#include "rgbd_msg/rgbd_statusPubSubTypes.h"
#include "tests/test_data.hpp"
#include "tests/unit/common/dds/dds_test_support.hpp"

extern char** environ;

namespace rgbd::agent {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

const std::string kXml = std::string(RGBD_SOURCE_DIR) + "/deploy/dds/one_host.xml";
const char kTum[] = "rgbd_dataset_freiburg1_xyz";
const char kOni[] = "openni2/test.oni";

using FrameSub = dds::Subscriber<rgbd_msg::RgbdFramePubSubType>;
using EndSub = dds::Subscriber<rgbd_msg::EndOfStreamPubSubType>;
using StatusSub = dds::Subscriber<rgbd_msg::ProcessStatusPubSubType>;
using AckPub = dds::Publisher<rgbd_msg::FrameAckPubSubType>;

// What one agent run delivered.
struct Received {
  std::vector<rgbd_msg::RgbdFrame> frames;
  std::optional<rgbd_msg::EndOfStream> end;
  std::vector<rgbd_msg::ProcessStatus> statuses;
  int exit_code = -1;
  std::string log;
};

class AgentStreamTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    domain_ =
        dds::testing::private_domain(std::string(info->test_suite_name()) + "." + info->name());
    scratch_ = fs::temp_directory_path() /
               ("rgbd_agent_stream_" + std::to_string(::getpid()) + "_" + info->name());
    fs::create_directories(scratch_);
  }
  // Killed runs leave segments; `fastdds shm clean` removes only those nobody holds.
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(scratch_, ec);
    if (std::system("fastdds shm clean >/dev/null 2>&1") != 0)
      std::fprintf(stderr, "fastdds shm clean failed\n");
  }

  // The consumer side of the topics, made before the agent starts so that
  // the agent's wait for a subscriber is what synchronises the two.
  struct Consumer {
    std::unique_ptr<dds::Participant> participant;
    std::unique_ptr<FrameSub> frames;
    std::unique_ptr<EndSub> end;
    std::unique_ptr<StatusSub> status;
    std::unique_ptr<AckPub> acks;
  };
  std::optional<Consumer> make_consumer() {
    Consumer c;
    auto p = dds::Participant::create(kXml, dds::kProfileOneHost, domain_);
    EXPECT_TRUE(p.ok()) << p.error();
    if (!p) return std::nullopt;
    c.participant = std::move(p.value());
    auto frames = FrameSub::create(*c.participant, dds::kTopicFrames, dds::TopicQos::replay(16));
    auto end = EndSub::create(*c.participant, dds::kTopicEndOfStream, dds::TopicQos::latched(1));
    auto status =
        StatusSub::create(*c.participant, dds::kTopicAgentStatus, dds::TopicQos::status());
    auto acks = AckPub::create(*c.participant, dds::kTopicFrameAck, dds::TopicQos::status());
    EXPECT_TRUE(frames.ok() && end.ok() && status.ok() && acks.ok());
    if (!frames || !end || !status || !acks) return std::nullopt;
    c.frames = std::move(frames.value());
    c.end = std::move(end.value());
    c.status = std::move(status.value());
    c.acks = std::move(acks.value());
    return c;
  }

  pid_t spawn_agent(const std::vector<std::string>& extra, const fs::path& log) {
    std::vector<std::string> args = {std::string(RGBD_BIN_DIR) + "/sensor_agent", "--domain",
                                     std::to_string(domain_)};
    args.insert(args.end(), extra.begin(), extra.end());
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
    pid_t pid = -1;
    const int rc = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    return rc == 0 ? pid : -1;
  }

  // Runs the agent with `args` and takes everything it sends; acknowledges
  // each frame when `ack`. `on_frame` may act on the agent mid-stream.
  Received run_agent(const std::vector<std::string>& args, bool ack,
                     const std::function<void(pid_t, size_t)>& on_frame = nullptr) {
    Received out;
    auto consumer = make_consumer();
    if (!consumer) return out;
    const fs::path log = scratch_ / ("agent_" + std::to_string(runs_++) + ".log");
    const pid_t pid = spawn_agent(args, log);
    EXPECT_GT(pid, 0);
    if (pid <= 0) return out;

    const auto deadline = Clock::now() + 180s;
    std::optional<Clock::time_point> exited_at;
    int status = 0;
    for (;;) {
      if (auto f = consumer->frames->take(50ms)) {
        if (ack) {
          rgbd_msg::FrameAck a;
          a.seq(f->seq());
          a.frames_consumed(out.frames.size() + 1);
          a.accepted(true);
          a.stream_id(f->stream_id());  // as slam_server does: the agent ignores other streams'
          EXPECT_TRUE(consumer->acks->publish(a).ok());
        }
        out.frames.push_back(std::move(*f));
        if (on_frame) on_frame(pid, out.frames.size());
      }
      while (auto e = consumer->end->take(0ms)) out.end = *e;
      while (auto s = consumer->status->take(0ms)) out.statuses.push_back(*s);
      if (!exited_at && waitpid(pid, &status, WNOHANG) == pid) exited_at = Clock::now();
      // The agent flushes before it exits: once it is gone, what it sent is
      // here or on its way through the listener; give that a moment.
      if (exited_at && out.end && out.frames.size() >= out.end->frame_count()) break;
      if (exited_at && Clock::now() - *exited_at > 10s) break;
      if (Clock::now() > deadline) {
        ADD_FAILURE() << "the agent did not finish in time";
        kill(pid, SIGKILL);
        waitpid(pid, &status, 0);
        exited_at = Clock::now();
        break;
      }
    }
    while (auto s = consumer->status->take(200ms)) out.statuses.push_back(*s);
    out.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    std::ifstream in(log);
    std::stringstream text;
    text << in.rdbuf();
    out.log = text.str();
    return out;
  }

  uint32_t domain_ = 0;
  fs::path scratch_;
  int runs_ = 0;
};

codec::EncodedFrame decode_msg(const rgbd_msg::RgbdFrame& msg) {
  auto encoded = dds::from_msg(msg);
  EXPECT_TRUE(encoded.ok()) << encoded.error();
  return encoded ? *encoded : codec::EncodedFrame{};
}

void expect_gap_free(const Received& r, size_t expected) {
  ASSERT_EQ(r.frames.size(), expected) << r.log;
  for (size_t i = 0; i < r.frames.size(); ++i) ASSERT_EQ(r.frames[i].seq(), i) << r.log;
  ASSERT_TRUE(r.end.has_value()) << r.log;
  EXPECT_EQ(r.end->frame_count(), expected);
  EXPECT_EQ(r.end->last_seq(), expected - 1);
}

TEST_F(AgentStreamTest, TumWindowReliablyPacedArrivesCompleteWithExactDepth) {
  RGBD_REQUIRE_DATA(kTum);
  const std::string folder = test::data_path(kTum);
  // The reference: what TumFolderSource itself reads, by colour stamp.
  auto source = TumFolderSource::open(folder);
  ASSERT_TRUE(source.ok()) << source.error();
  std::map<int64_t, RgbdFrame> expected;
  for (SourceItem item = (*source)->next(); item.kind != SourceItem::Kind::kEnd;
       item = (*source)->next())
    if (item.kind == SourceItem::Kind::kFrame) expected[item.frame.stamp_ns] = item.frame;
  ASSERT_GT(expected.size(), 100u);

  const Received r = run_agent({"--source", "tum:" + folder, "--pace", "reliable", "--ack-window",
                                "4", "--log-level", "info"},
                               /*ack=*/true);
  EXPECT_EQ(r.exit_code, 0) << r.log;
  expect_gap_free(r, expected.size());
  double color_error_sum = 0.0;
  for (const auto& msg : r.frames) {
    const codec::EncodedFrame encoded = decode_msg(msg);
    EXPECT_EQ(encoded.depth_codec, codec::DepthCodec::kZstd);
    EXPECT_EQ(encoded.camera_id, std::string("tum:") + kTum);
    auto decoded = codec::decode_frame(encoded);
    ASSERT_TRUE(decoded.ok()) << decoded.error();
    auto it = expected.find(msg.stamp_ns());
    ASSERT_NE(it, expected.end()) << "frame " << msg.seq() << " has a stamp the folder lacks";
    EXPECT_EQ(msg.depth_stamp_ns(), it->second.depth_stamp_ns);
    EXPECT_EQ(cv::countNonZero(decoded->depth != it->second.depth), 0)
        << "depth of frame " << msg.seq() << " differs from the PNG";
    color_error_sum += cv::norm(decoded->color, it->second.color, cv::NORM_L1) /
                       static_cast<double>(decoded->color.total() * 3);
    EXPECT_GT(msg.sharpness(), 0.0f);
  }
  // JPEG at quality 90: about one grey level off on average.
  EXPECT_LT(color_error_sum / static_cast<double>(r.frames.size()), 4.0);

  ASSERT_FALSE(r.statuses.empty()) << r.log;
  const rgbd_msg::ProcessStatus& last = r.statuses.back();
  EXPECT_EQ(last.process(), "sensor_agent");
  EXPECT_EQ(last.frames_out(), expected.size());
  EXPECT_GE(last.frames_in(), expected.size());
  EXPECT_NE(r.log.find("CPU:"), std::string::npos) << r.log;
  EXPECT_NE(r.log.find("ms per frame"), std::string::npos) << r.log;
  std::printf("%s", r.log.substr(r.log.find("sensor_agent: ")).c_str());
}

TEST_F(AgentStreamTest, KinectRecordingStreamsAllTwelveFrames) {
  RGBD_REQUIRE_DATA(kOni);
  // The README: 12 depth + 12 colour frames, 640x480, depth in millimetres.
  const Received r = run_agent(
      {"--source", "oni:" + test::data_path(kOni), "--pace", "max", "--depth-codec", "rvl"},
      /*ack=*/false);
  EXPECT_EQ(r.exit_code, 0) << r.log;
  expect_gap_free(r, 12);
  for (const auto& msg : r.frames) {
    const codec::EncodedFrame encoded = decode_msg(msg);
    EXPECT_EQ(encoded.camera_id, "oni:test");
    EXPECT_EQ(encoded.depth_codec, codec::DepthCodec::kRvl);
    EXPECT_EQ(encoded.camera.depth_units_per_metre, 1000.0);
    auto decoded = codec::decode_frame(encoded);
    ASSERT_TRUE(decoded.ok()) << decoded.error();
    EXPECT_EQ(decoded->color.size(), cv::Size(640, 480));
    EXPECT_EQ(decoded->depth.size(), cv::Size(640, 480));
    // About three quarters of the pixels carry depth in every frame.
    const double valid = cv::countNonZero(decoded->depth) / 307200.0;
    EXPECT_GT(valid, 0.70);
    EXPECT_LT(valid, 0.80);
  }
}

TEST_F(AgentStreamTest, RecordingReplaysTheSentBytesExactly) {
  RGBD_REQUIRE_DATA(kTum);
  const fs::path file = scratch_ / "fr1_xyz.rgbdrec";
  const Received first =
      run_agent({"--source", "tum:" + test::data_path(kTum), "--max-frames", "25", "--pace",
                 "reliable", "--depth-codec", "png16", "--record", file.string()},
                /*ack=*/true);
  EXPECT_EQ(first.exit_code, 0) << first.log;
  expect_gap_free(first, 25);
  ASSERT_TRUE(fs::exists(file)) << first.log;

  // Different codec settings must not matter: recorded frames pass through.
  const Received second = run_agent({"--source", "recording:" + file.string(), "--pace", "max",
                                     "--depth-codec", "zstd", "--jpeg-quality", "50"},
                                    /*ack=*/false);
  EXPECT_EQ(second.exit_code, 0) << second.log;
  expect_gap_free(second, 25);
  for (size_t i = 0; i < 25; ++i) {
    const auto& a = first.frames[i];
    const auto& b = second.frames[i];
    SCOPED_TRACE("frame " + std::to_string(i));
    EXPECT_EQ(a.stamp_ns(), b.stamp_ns());
    EXPECT_EQ(a.depth_stamp_ns(), b.depth_stamp_ns());
    EXPECT_EQ(a.camera_id(), b.camera_id());
    EXPECT_EQ(a.color_codec(), b.color_codec());
    EXPECT_EQ(a.depth_codec(), b.depth_codec());
    EXPECT_EQ(b.depth_codec(), rgbd_msg::DEPTH_CODEC_PNG16);
    EXPECT_TRUE(a.color() == b.color()) << "colour bytes differ";
    EXPECT_TRUE(a.depth() == b.depth()) << "depth bytes differ";
    EXPECT_EQ(a.sharpness(), b.sharpness());
    EXPECT_TRUE(a.intrinsics() == b.intrinsics());
  }
}

TEST_F(AgentStreamTest, SigintStopsCleanlyWithTheEndOfStream) {
  bool signalled = false;
  // Looping synthetic frames at the recorded 30 Hz never end by themselves.
  const Received r =
      run_agent({"--source", "synthetic:desk", "--frames", "30", "--loop", "--pace", "recorded"},
                /*ack=*/false, [&](pid_t pid, size_t frames) {
                  if (frames == 5 && !signalled) {
                    signalled = true;
                    kill(pid, SIGINT);
                  }
                });
  ASSERT_TRUE(signalled) << r.log;
  EXPECT_EQ(r.exit_code, 0) << r.log;
  ASSERT_TRUE(r.end.has_value()) << r.log;
  // Replay QoS: whatever was sent before the stop arrived, and the end says how much.
  EXPECT_EQ(r.frames.size(), r.end->frame_count()) << r.log;
  EXPECT_GE(r.frames.size(), 5u);
  EXPECT_NE(r.log.find("stopped by signal"), std::string::npos) << r.log;
}

}  // namespace
}  // namespace rgbd::agent
