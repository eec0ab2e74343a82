// slam_server --dds as a real process on a private domain: this test plays
// the agent (real fr1 frames, with bad ones injected), a map server that
// subscribes from the start and a viewer that joins late.

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "common/codecs/encoded_frame.hpp"
#include "common/dds/frame_messages.hpp"
#include "common/dds/participant.hpp"
#include "common/dds/publisher.hpp"
#include "common/dds/slam_messages.hpp"
#include "common/dds/subscriber.hpp"
#include "common/dds/topics.hpp"
#include "common/sources/tum_folder_source.hpp"
#include "common/tum_io.hpp"
#include "rgbd_msg/rgbd_framePubSubTypes.h"
#include "rgbd_msg/rgbd_slamPubSubTypes.h"
#include "rgbd_msg/rgbd_statusPubSubTypes.h"
#include "tests/process_util.hpp"
#include "tests/test_data.hpp"
#include "tests/unit/common/dds/dds_test_support.hpp"

namespace rgbd {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;

const std::string kXml = std::string(RGBD_SOURCE_DIR) + "/deploy/dds/one_host.xml";
const std::string kFr1 = "rgbd_dataset_freiburg1_xyz";

using FramePub = dds::Publisher<rgbd_msg::RgbdFramePubSubType>;
using EndPub = dds::Publisher<rgbd_msg::EndOfStreamPubSubType>;
using AckSub = dds::Subscriber<rgbd_msg::FrameAckPubSubType>;
using KeyframeSub = dds::Subscriber<rgbd_msg::KeyframePubSubType>;
using GraphSub = dds::Subscriber<rgbd_msg::OptimizedGraphPubSubType>;
using StatusSub = dds::Subscriber<rgbd_msg::ProcessStatusPubSubType>;
using PoseSub = dds::Subscriber<rgbd_msg::TrackedPosePubSubType>;

class SlamNodeProcess : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    domain_ = dds::testing::private_domain(std::string(info->name()));
    dir_ = fs::temp_directory_path() / ("slam_node_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override {
    fs::remove_all(dir_);
    if (std::system("fastdds shm clean >/dev/null 2>&1") != 0) std::fprintf(stderr, "shm clean\n");
  }
  uint32_t domain_ = 0;
  fs::path dir_;
};

// Keeps the newest `last` sample and counts them, on a thread of its own.
template <typename Sub, typename Msg>
struct Collector {
  std::unique_ptr<Sub> sub;
  std::thread thread;
  std::atomic<bool> stop{false};
  std::mutex mutex;
  std::vector<Msg> samples;

  void start() {
    thread = std::thread([this] {
      while (!stop) {
        if (auto s = sub->take(20ms)) {
          std::lock_guard<std::mutex> lock(mutex);
          samples.push_back(std::move(*s));
        }
      }
    });
  }
  void finish() {
    stop = true;
    if (thread.joinable()) thread.join();
  }
  ~Collector() { finish(); }
};

TEST_F(SlamNodeProcess, RejectsBadFramesCountsThemAndServesLateJoiners) {
  RGBD_REQUIRE_DATA(kFr1);
  constexpr uint64_t kFrames = 60;
  auto source = TumFolderSource::open(test::data_path(kFr1), {});
  ASSERT_TRUE(source.ok()) << source.error();
  const CameraIntrinsics camera = (*source)->camera();
  std::vector<codec::EncodedFrame> frames;
  while (frames.size() < kFrames) {
    SourceItem item = (*source)->next();
    ASSERT_EQ(item.kind, SourceItem::Kind::kFrame);
    item.frame.sequence = frames.size();
    auto e = codec::encode_frame(item.frame, camera, {}, "fr1");
    ASSERT_TRUE(e.ok()) << e.error();
    frames.push_back(std::move(*e));
  }

  const std::string trajectory = (dir_ / "trajectory.txt").string();
  test::ChildProcess server(
      {RGBD_BIN_DIR "/slam_server", "--dds", "--domain", std::to_string(domain_), "--dds-xml", kXml,
       "--trajectory", trajectory, "--status-period", "0.2"},
      (dir_ / "server.log").string());
  ASSERT_TRUE(server.started());

  auto participant = dds::Participant::create(kXml, dds::kProfileOneHost, domain_);
  ASSERT_TRUE(participant.ok()) << participant.error();
  auto pub = FramePub::create(**participant, dds::kTopicFrames,
                              dds::TopicQos::replay(32).with_liveliness(dds::kFramesLiveliness));
  auto end = EndPub::create(**participant, dds::kTopicEndOfStream, dds::TopicQos::latched(1));
  auto acks = AckSub::create(**participant, dds::kTopicFrameAck, dds::TopicQos::status());
  ASSERT_TRUE(pub.ok() && end.ok() && acks.ok());
  Collector<KeyframeSub, rgbd_msg::Keyframe> early;
  early.sub = std::move(
      KeyframeSub::create(**participant, dds::kTopicKeyframes, dds::TopicQos::latched(4096))
          .value());
  early.start();
  Collector<StatusSub, rgbd_msg::ProcessStatus> status;
  status.sub = std::move(
      StatusSub::create(**participant, dds::kTopicSlamStatus, dds::TopicQos::status()).value());
  status.start();
  Collector<PoseSub, rgbd_msg::TrackedPose> poses;
  poses.sub = std::move(
      PoseSub::create(**participant, dds::kTopicPose, dds::TopicQos::live(8), 256).value());
  poses.start();
  ASSERT_TRUE((*pub)->wait_for_matched(1, 30s)) << server.output();

  // What goes on the wire, in order: the good frames plus one of each bad kind.
  std::vector<rgbd_msg::RgbdFrame> wire;
  std::map<std::string, int> injected;
  for (uint64_t i = 0; i < kFrames; ++i) {
    rgbd_msg::RgbdFrame msg = dds::to_msg(frames[i]);
    if (i == 5) {
      msg.color().resize(msg.color().size() / 2);
      ++injected["corrupt_color"];
    } else if (i == 10) {
      msg.depth_codec(rgbd_msg::DEPTH_CODEC_RVL_ZSTD);
      ++injected["unknown_codec"];
    } else if (i == 15) {
      msg.intrinsics().fx(std::nan(""));
      ++injected["bad_intrinsics"];
    } else if (i == 30) {
      msg.intrinsics().width(320);
      ++injected["camera_changed"];
    } else if (i == 35) {
      for (size_t b = 16; b < msg.depth().size(); b += 7) msg.depth()[b] ^= 0xA5;
      ++injected["corrupt_depth"];
    }
    wire.push_back(msg);
    if (i == 20) {
      wire.push_back(msg);
      ++injected["duplicate_seq"];
    }
    if (i == 25) {
      wire.push_back(dds::to_msg(frames[24]));
      ++injected["out_of_order_seq"];
    }
  }
  const uint64_t bad = 7;  // frames 5, 10, 15, 30, 35 refused; 20 twice; 24 late

  // Replay with a window of 4 unacknowledged frames, as the agent does.
  std::unique_ptr<Collector<KeyframeSub, rgbd_msg::Keyframe>> late;
  uint64_t acked = 0;
  for (size_t i = 0; i < wire.size(); ++i) {
    while (i >= acked + 4) {
      auto ack = (*acks)->take(30s);
      ASSERT_TRUE(ack.has_value()) << "no ack\n" << server.output();
      acked = ack->frames_consumed();
    }
    ASSERT_TRUE((*pub)->publish(wire[i]).ok());
    if (i == 40 && !late) {
      // A viewer joining halfway must still get every keyframe made so far.
      late = std::make_unique<Collector<KeyframeSub, rgbd_msg::Keyframe>>();
      late->sub = std::move(
          KeyframeSub::create(**participant, dds::kTopicKeyframes, dds::TopicQos::latched(4096))
              .value());
      late->start();
    }
  }
  rgbd_msg::EndOfStream eos;
  eos.frame_count(kFrames);
  eos.last_seq(kFrames - 1);
  ASSERT_TRUE((*end)->publish(eos).ok());
  ASSERT_EQ(server.wait(120s), 0) << server.output();
  std::this_thread::sleep_for(200ms);  // the last samples are in flight to our listeners
  early.finish();
  late->finish();
  status.finish();
  poses.finish();

  // Every refusal counted under its reason; the good frames all tracked.
  ASSERT_FALSE(status.samples.empty());
  const ProcessStatusRecord last = dds::from_msg(status.samples.back());
  EXPECT_EQ(last.frames_in, wire.size());
  EXPECT_EQ(last.rejected_total(), bad);
  for (const auto& [reason, count] : injected) {
    auto it = last.rejected.find(reason);
    ASSERT_NE(it, last.rejected.end()) << reason;
    EXPECT_EQ(it->second, static_cast<uint64_t>(count)) << reason;
  }
  EXPECT_EQ(last.dropped, 0u);
  EXPECT_EQ(last.frames_out, kFrames - 5);
  auto written = read_trajectory(trajectory);
  ASSERT_TRUE(written.ok()) << written.error();
  EXPECT_EQ(written->size(), kFrames - 5);
  EXPECT_GE(poses.samples.size(), (kFrames - 5) * 9 / 10);  // best-effort, one host

  std::set<int64_t> early_ids, late_ids;
  for (const auto& k : early.samples) early_ids.insert(k.id());
  for (const auto& k : late->samples) late_ids.insert(k.id());
  EXPECT_GE(early_ids.size(), 2u);
  EXPECT_EQ(early_ids, late_ids);
  EXPECT_EQ(early.samples.size(), early_ids.size());  // each once
  for (const auto& k : early.samples) {
    // The agent's bytes, passed through unchanged.
    ASSERT_LT(k.frame_seq(), kFrames);
    EXPECT_EQ(k.depth(), frames[k.frame_seq()].depth);
    EXPECT_EQ(k.color(), frames[k.frame_seq()].color);
  }
}

}  // namespace
}  // namespace rgbd
