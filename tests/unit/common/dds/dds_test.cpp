// rgbd_dds on a private domain per test, one host only (deploy/dds/one_host.xml).

#include <gtest/gtest.h>

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>
#include <chrono>
#include <cinttypes>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include <fastdds/dds/topic/TopicDataType.hpp>

#include "common/dds/participant.hpp"
#include "common/dds/publisher.hpp"
#include "common/dds/subscriber.hpp"
#include "common/dds/topics.hpp"
#include "rgbd_msg/rgbd_framePubSubTypes.h"
#include "rgbd_msg/rgbd_slamPubSubTypes.h"
#include "rgbd_msg/rgbd_statusPubSubTypes.h"
#include "tests/unit/common/dds/dds_test_support.hpp"

extern char** environ;

namespace rgbd::dds {
namespace {

using namespace std::chrono_literals;
namespace t = testing;

const std::string kXml = std::string(RGBD_SOURCE_DIR) + "/deploy/dds/one_host.xml";

class DdsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    domain_ = t::private_domain(std::string(info->test_suite_name()) + "." + info->name());
  }
  // Killed or crashed runs leave segments; `fastdds shm clean` removes only
  // those nobody holds any more, so other tests running now are safe.
  void TearDown() override {
    if (std::system("fastdds shm clean >/dev/null 2>&1") != 0) {
      std::fprintf(stderr, "fastdds shm clean failed\n");
    }
  }
  std::unique_ptr<Participant> participant() {
    auto p = Participant::create(kXml, kProfileOneHost, domain_);
    EXPECT_TRUE(p.ok()) << p.error();
    return p.ok() ? std::move(p.value()) : nullptr;
  }
  uint32_t domain_ = 0;
};

using FramePub = Publisher<rgbd_msg::RgbdFramePubSubType>;
using FrameSub = Subscriber<rgbd_msg::RgbdFramePubSubType>;

TEST_F(DdsTest, ReliableReplayDeliversEveryLargeFrameIntact) {
  auto a = participant();
  auto b = participant();
  ASSERT_TRUE(a && b);
  auto pub = FramePub::create(*a, kTopicFrames, TopicQos::replay(16));
  ASSERT_TRUE(pub.ok()) << pub.error();
  auto sub = FrameSub::create(*b, kTopicFrames, TopicQos::replay(16), 4);
  ASSERT_TRUE(sub.ok()) << sub.error();
  ASSERT_TRUE((*pub)->wait_for_matched(1, 20s));
  ASSERT_TRUE((*sub)->wait_for_matched(1, 20s));

  constexpr uint64_t kFrames = 100;
  std::vector<rgbd_msg::RgbdFrame> frames;
  for (uint64_t i = 0; i < kFrames; ++i) frames.push_back(t::make_frame(i));
  const size_t frame_bytes = t::kColorBytes + t::kDepthBytes;

  const auto start = std::chrono::steady_clock::now();
  std::thread producer([&] {
    for (const auto& f : frames) {
      Status s = (*pub)->publish(f);
      EXPECT_TRUE(s.ok()) << s.error();
    }
  });
  uint64_t got = 0;
  for (; got < kFrames; ++got) {
    auto f = (*sub)->take(20s);
    if (!f) break;
    ASSERT_EQ(f->seq(), got);  // reliable: in order, no gap
    ASSERT_TRUE(*f == frames[got]) << "frame " << got << " differs";
  }
  producer.join();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(got, kFrames);
  EXPECT_EQ((*sub)->counters().received, kFrames);
  EXPECT_EQ((*sub)->counters().dropped, 0u);
  std::printf("in-process reliable: %" PRIu64 " x %.2f MB in %.3f s = %.0f MB/s\n", got,
              static_cast<double>(frame_bytes) / 1e6, seconds,
              static_cast<double>(got * frame_bytes) / 1e6 / seconds);
}

// Disabled: a known limit of Fast DDS 2.9 intraprocess delivery. With a
// KEEP_ALL reader history of 4 in the same process, a write can time out
// under CPU load although the listener takes every sample at once (passed
// alone, failed in a loaded ctest run: write timed out at frame 4 of 30).
// The system never relies on it: agent and server are separate processes,
// and the agent's ack window bounds what is in flight (pipeline_replay_test,
// TwoProcessesExchangeFramesReliably).
TEST_F(DdsTest, DISABLED_ReliableSlowConsumerInOneProcess) {
  auto a = participant();
  auto b = participant();
  ASSERT_TRUE(a && b);
  auto pub = FramePub::create(*a, kTopicFrames, TopicQos::replay(4));
  auto sub = FrameSub::create(*b, kTopicFrames, TopicQos::replay(4), 2);
  ASSERT_TRUE(pub.ok() && sub.ok());
  ASSERT_TRUE((*pub)->wait_for_matched(1, 20s));
  constexpr uint64_t kFrames = 30;
  std::thread producer([&] {
    for (uint64_t i = 0; i < kFrames; ++i) {
      Status s = (*pub)->publish(t::make_frame(i, 100 * 1024, 50 * 1024));
      EXPECT_TRUE(s.ok()) << s.error();
    }
  });
  for (uint64_t i = 0; i < kFrames; ++i) {
    std::this_thread::sleep_for(10ms);  // slower than the producer
    auto f = (*sub)->take(20s);
    ASSERT_TRUE(f.has_value()) << "frame " << i << " missing";
    EXPECT_EQ(f->seq(), i);
  }
  producer.join();
  EXPECT_EQ((*sub)->counters().dropped, 0u);
}

TEST_F(DdsTest, LateJoinerGetsKeyframeHistoryAndLatestStatus) {
  auto a = participant();
  ASSERT_TRUE(a);
  auto kf_pub =
      Publisher<rgbd_msg::KeyframePubSubType>::create(*a, kTopicKeyframes, TopicQos::latched(100));
  auto st_pub = Publisher<rgbd_msg::ProcessStatusPubSubType>::create(*a, kTopicSlamStatus,
                                                                     TopicQos::status());
  ASSERT_TRUE(kf_pub.ok() && st_pub.ok());
  constexpr int64_t kKeyframes = 10;
  for (int64_t id = 0; id < kKeyframes; ++id) {
    rgbd_msg::Keyframe kf;
    kf.id(id);
    kf.stamp_ns(id * 1000);
    kf.pose().position().x(0.1 * static_cast<double>(id));
    kf.pose().orientation().w(1.0);
    t::fill_bytes(kf.color(), 20000, static_cast<uint64_t>(id));
    ASSERT_TRUE((*kf_pub)->publish(kf).ok());
  }
  for (uint64_t n = 1; n <= 3; ++n) {
    rgbd_msg::ProcessStatus st;
    st.process("slam_server");
    st.frames_in(n);
    rgbd_msg::RejectCount r;
    r.reason("blurred");
    r.count(n);
    st.rejected().push_back(r);
    ASSERT_TRUE((*st_pub)->publish(st).ok());
  }

  // Joins after everything was published.
  auto b = participant();
  ASSERT_TRUE(b);
  auto kf_sub = Subscriber<rgbd_msg::KeyframePubSubType>::create(*b, kTopicKeyframes,
                                                                 TopicQos::latched(100), 4);
  auto st_sub = Subscriber<rgbd_msg::ProcessStatusPubSubType>::create(*b, kTopicSlamStatus,
                                                                      TopicQos::status(), 4);
  ASSERT_TRUE(kf_sub.ok() && st_sub.ok());
  for (int64_t id = 0; id < kKeyframes; ++id) {
    auto kf = (*kf_sub)->take(20s);
    ASSERT_TRUE(kf.has_value()) << "keyframe " << id << " missing";
    EXPECT_EQ(kf->id(), id);
    std::vector<uint8_t> expected;
    t::fill_bytes(expected, 20000, static_cast<uint64_t>(id));
    EXPECT_EQ(kf->color(), expected);
  }
  auto st = (*st_sub)->take(20s);
  ASSERT_TRUE(st.has_value());
  EXPECT_EQ(st->frames_in(), 3u);  // keep-last 1: only the newest
  ASSERT_EQ(st->rejected().size(), 1u);
  EXPECT_EQ(st->rejected()[0].reason(), "blurred");
  EXPECT_FALSE((*st_sub)->take(300ms).has_value());
}

// One consumer, several topics: every subscriber attached to a SampleSignal
// raises it, so one wait covers them all; samples queued before attach()
// raise it at once.
TEST_F(DdsTest, OneSignalWakesTheConsumerOfSeveralSubscribers) {
  auto a = participant();
  auto b = participant();
  ASSERT_TRUE(a && b);
  auto status_pub = Publisher<rgbd_msg::ProcessStatusPubSubType>::create(*a, kTopicSlamStatus,
                                                                         TopicQos::status());
  auto graph_pub =
      Publisher<rgbd_msg::OptimizedGraphPubSubType>::create(*a, kTopicGraph, TopicQos::latched(1));
  ASSERT_TRUE(status_pub.ok() && graph_pub.ok());
  rgbd_msg::ProcessStatus st;
  st.process("slam_server");
  st.frames_in(7);
  ASSERT_TRUE((*status_pub)->publish(st).ok());  // before the reader exists: its history

  auto status_sub = Subscriber<rgbd_msg::ProcessStatusPubSubType>::create(*b, kTopicSlamStatus,
                                                                          TopicQos::status());
  auto graph_sub =
      Subscriber<rgbd_msg::OptimizedGraphPubSubType>::create(*b, kTopicGraph, TopicQos::latched(1));
  ASSERT_TRUE(status_sub.ok() && graph_sub.ok());
  ASSERT_TRUE((*status_sub)->wait_for_matched(1, 20s));
  ASSERT_TRUE((*graph_sub)->wait_for_matched(1, 20s));
  // The history arrives within the deadline; it is queued before attach().
  const auto deadline = std::chrono::steady_clock::now() + 20s;
  while ((*status_sub)->counters().received == 0 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(10ms);
  ASSERT_EQ((*status_sub)->counters().received, 1u) << "the status history never arrived";

  SampleSignal signal;
  EXPECT_FALSE(signal.lower());
  (*status_sub)->attach(&signal);
  (*graph_sub)->attach(&signal);
  EXPECT_TRUE(signal.lower()) << "a queued sample did not raise the signal on attach";
  EXPECT_FALSE(signal.wait_until(std::chrono::steady_clock::now() + 50ms));
  auto s = (*status_sub)->take(0ms);
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->frames_in(), 7u);
  EXPECT_FALSE((*status_sub)->take(0ms).has_value());

  // A sample on the other topic wakes the same wait.
  rgbd_msg::OptimizedGraph g;
  g.version(3);
  ASSERT_TRUE((*graph_pub)->publish(g).ok());
  EXPECT_TRUE(signal.wait_until(std::chrono::steady_clock::now() + 20s))
      << "the graph sample did not raise the signal";
  auto got = (*graph_sub)->take(0ms);
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->version(), 3u);
  (*status_sub)->attach(nullptr);
  (*graph_sub)->attach(nullptr);
}

TEST_F(DdsTest, BestEffortLiveDropsForSlowSubscriberAndCounts) {
  auto a = participant();
  auto b = participant();
  ASSERT_TRUE(a && b);
  auto pub = FramePub::create(*a, kTopicFrames, TopicQos::live(2));
  auto sub = FrameSub::create(*b, kTopicFrames, TopicQos::live(2), 2);
  ASSERT_TRUE(pub.ok() && sub.ok());
  ASSERT_TRUE((*pub)->wait_for_matched(1, 20s));
  ASSERT_TRUE((*sub)->wait_for_matched(1, 20s));

  constexpr uint64_t kFrames = 100;
  std::thread producer([&] {
    for (uint64_t i = 0; i < kFrames; ++i) {
      EXPECT_TRUE((*pub)->publish(t::make_frame(i, 100 * 1024, 50 * 1024)).ok());
      std::this_thread::sleep_for(1ms);
    }
  });
  uint64_t taken = 0;
  uint64_t last_seq = 0;
  while (auto f = (*sub)->take(1s)) {
    if (taken > 0) {
      EXPECT_GT(f->seq(), last_seq);  // drops, never reorders
    }
    last_seq = f->seq();
    ++taken;
    std::this_thread::sleep_for(20ms);  // a consumer far slower than 1 kHz
  }
  producer.join();
  const SubscriberCounters c = (*sub)->counters();
  std::printf("best effort: published %" PRIu64 ", received %" PRIu64 ", dropped %" PRIu64
              ", taken %" PRIu64 ", lost %" PRIu64 "\n",
              kFrames, c.received, c.dropped, taken, c.lost);
  EXPECT_GT(taken, 0u);
  EXPECT_LT(taken, kFrames);
  EXPECT_LE(c.received, kFrames);
  EXPECT_EQ(taken + c.dropped, c.received);
}

// Starts `args` (args[0] the program) and returns its pid, or -1.
pid_t spawn(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = -1;
  if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0) return -1;
  return pid;
}

// Exit code of `pid`, killing it after `timeout` (then -1).
int wait_exit(pid_t pid, std::chrono::seconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  int status = 0;
  while (waitpid(pid, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > deadline) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      return -1;
    }
    std::this_thread::sleep_for(20ms);
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST_F(DdsTest, TwoProcessesExchangeFramesReliably) {
  constexpr uint64_t kFrames = 100;
  const std::string domain = std::to_string(domain_);
  const std::string out = ::testing::TempDir() + "dds_echo_" + std::to_string(::getpid()) + ".txt";
  std::remove(out.c_str());
  const pid_t sub = spawn({RGBD_DDS_ECHO, "sub", kXml, domain, std::to_string(kFrames), out});
  ASSERT_GT(sub, 0);
  const pid_t pub = spawn({RGBD_DDS_ECHO, "pub", kXml, domain, std::to_string(kFrames)});
  ASSERT_GT(pub, 0);
  EXPECT_EQ(wait_exit(pub, std::chrono::seconds(90)), 0);
  EXPECT_EQ(wait_exit(sub, std::chrono::seconds(90)), 0);

  uint64_t expected = t::kFnvBasis;
  for (uint64_t i = 0; i < kFrames; ++i) expected = t::frame_checksum(expected, t::make_frame(i));
  std::ifstream in(out);
  uint64_t count = 0;
  std::string checksum;
  double mbps = 0;
  double median_ms = 0;
  ASSERT_TRUE(in >> count >> checksum >> mbps >> median_ms) << "no result in " << out;
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016" PRIx64, expected);
  EXPECT_EQ(count, kFrames);
  EXPECT_EQ(checksum, std::string(hex));
  std::printf("two processes: %" PRIu64
              " frames of %.2f MB, %.0f MB/s, median latency %.2f ms "
              "(burst, includes queueing)\n",
              count, static_cast<double>(t::kColorBytes + t::kDepthBytes) / 1e6, mbps, median_ms);
  std::remove(out.c_str());
}

// Raw bytes under the frame type's name: what anyone on the domain can send,
// whether or not the frame type support would have produced them.
class RawFrameBytesType : public eprosima::fastdds::dds::TopicDataType {
 public:
  using type = std::vector<uint8_t>;
  RawFrameBytesType() {
    setName("rgbd_msg::RgbdFrame");
    m_typeSize = 1u << 16;
    m_isGetKeyDefined = false;
  }
  bool serialize(void* data, eprosima::fastrtps::rtps::SerializedPayload_t* payload) override {
    const auto& bytes = *static_cast<type*>(data);
    if (bytes.size() > payload->max_size) return false;
    std::memcpy(payload->data, bytes.data(), bytes.size());
    payload->length = static_cast<uint32_t>(bytes.size());
    return true;
  }
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t*, void*) override { return false; }
  std::function<uint32_t()> getSerializedSizeProvider(void* data) override {
    return [data] { return static_cast<uint32_t>(static_cast<type*>(data)->size()); };
  }
  void* createData() override { return new type(); }
  void deleteData(void* data) override { delete static_cast<type*>(data); }
  bool getKey(void*, eprosima::fastrtps::rtps::InstanceHandle_t*, bool) override { return false; }
};

std::vector<uint8_t> frame_bytes(const rgbd_msg::RgbdFrame& frame) {
  rgbd_msg::RgbdFramePubSubType type;
  rgbd_msg::RgbdFrame copy = frame;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&copy)());
  EXPECT_TRUE(type.serialize(&copy, &payload));
  return std::vector<uint8_t>(payload.data, payload.data + payload.length);
}

// Found by fuzz_frame_message: the generated deserialize() lets Fast CDR's
// BadParamException out (a first byte other than 0, a boolean other than 0
// or 1), through take() and the listener into Fast DDS's receive thread, so
// one such sample terminated any subscriber (std::terminate). Now it is
// dropped and the reader goes on.
TEST_F(DdsTest, MalformedSampleIsDroppedAndTheReaderGoesOn) {
  auto a = participant();
  auto b = participant();
  ASSERT_TRUE(a && b);
  auto raw = Publisher<RawFrameBytesType>::create(*a, kTopicFrames, TopicQos::replay(16));
  ASSERT_TRUE(raw.ok()) << raw.error();
  auto sub = FrameSub::create(*b, kTopicFrames, TopicQos::replay(16), 4);
  ASSERT_TRUE(sub.ok()) << sub.error();
  ASSERT_TRUE((*raw)->wait_for_matched(1, 20s));
  ASSERT_TRUE((*sub)->wait_for_matched(1, 20s));

  const std::vector<uint8_t> good = frame_bytes(t::make_frame(7, 300, 200));
  std::vector<uint8_t> bad_encapsulation = good;
  bad_encapsulation[0] = 0x0a;  // BadParamException in read_encapsulation()
  const std::vector<uint8_t> truncated(good.begin(), good.begin() + 40);  // NotEnoughMemory
  for (const auto& bytes : {bad_encapsulation, truncated, std::vector<uint8_t>{0x0a}, good}) {
    Status s = (*raw)->publish(bytes);
    ASSERT_TRUE(s.ok()) << s.error();
  }
  auto f = (*sub)->take(20s);
  ASSERT_TRUE(f.has_value());
  EXPECT_EQ(f->seq(), 7u);
  EXPECT_FALSE((*sub)->take(300ms).has_value());
  EXPECT_EQ((*sub)->counters().received, 1u);
}

}  // namespace
}  // namespace rgbd::dds
