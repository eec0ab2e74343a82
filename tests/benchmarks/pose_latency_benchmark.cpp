// Publish-to-pose latency of `slam_server --dds` on one host: the real fr1
// frames, pre-encoded (JPEG + zstd, the agent's default) so that encoding is
// not part of the measurement, go to a server child process on a private
// domain; for every seq the time from just before publish() to the arrival
// of that seq on slam/pose is recorded. Two pacings:
//   rate   : one frame every 1/rate s on a fixed schedule (camera-like, 30 Hz)
//   window : the next frame only when the previous one's ack came back
//            (window 1): the pure per-frame service time, no queueing
// each with live (best-effort) and replay (reliable) frames QoS. A fresh
// server per run, so every run starts from an empty map.
// Baselines, to tell where the time goes: this executable re-run as an echo
// server with slam_server's endpoints and QoS, answering every frame with a
// pose and an ack at once ("echo": DDS only) or after decoding it ("decode").
// Usage: pose_latency_benchmark [--frames N] [--repetitions N] [--qos live|replay|both]
//          [--mode rate|window|both] [--baseline none|echo|decode|both] [--rate HZ]
//          [--keep-log]
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/codecs/encoded_frame.hpp"
#include "common/dds/frame_messages.hpp"
#include "common/dds/participant.hpp"
#include "common/dds/publisher.hpp"
#include "common/dds/subscriber.hpp"
#include "common/dds/topics.hpp"
#include "common/logging.hpp"
#include "common/sources/tum_folder_source.hpp"
#include "common/timing.hpp"
#include "rgbd_msg/rgbd_framePubSubTypes.h"
#include "rgbd_msg/rgbd_slamPubSubTypes.h"
#include "rgbd_msg/rgbd_statusPubSubTypes.h"
#include "tests/process_util.hpp"
#include "tests/unit/common/dds/dds_test_support.hpp"

namespace {

namespace fs = std::filesystem;
namespace dds = rgbd::dds;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

using FramePub = dds::Publisher<rgbd_msg::RgbdFramePubSubType>;
using FrameSub = dds::Subscriber<rgbd_msg::RgbdFramePubSubType>;
using EndPub = dds::Publisher<rgbd_msg::EndOfStreamPubSubType>;
using EndSub = dds::Subscriber<rgbd_msg::EndOfStreamPubSubType>;
using AckPub = dds::Publisher<rgbd_msg::FrameAckPubSubType>;
using AckSub = dds::Subscriber<rgbd_msg::FrameAckPubSubType>;
using PosePub = dds::Publisher<rgbd_msg::TrackedPosePubSubType>;
using PoseSub = dds::Subscriber<rgbd_msg::TrackedPosePubSubType>;
using StatusPub = dds::Publisher<rgbd_msg::ProcessStatusPubSubType>;
using StatusSub = dds::Subscriber<rgbd_msg::ProcessStatusPubSubType>;

// The title slam_server prints above its node-thread timings; the echo
// server prints the same, so one parser reads both.
constexpr const char* kNodeTimingsTitle = "per-stage timing (node thread):";
constexpr const char* kFrontendTimingsTitle = "per-stage timing (front-end thread):";

std::atomic<bool> g_stop{false};
void on_signal(int) {
  g_stop = true;
}

struct Options {
  std::string dataset = std::string(RGBD_SOURCE_DIR) + "/../shared/data/rgbd_dataset_freiburg1_xyz";
  std::string xml = std::string(RGBD_SOURCE_DIR) + "/deploy/dds/one_host.xml";
  std::string server = RGBD_SLAM_SERVER_PATH;
  std::string config;
  size_t frames = 200;
  int repetitions = 1;
  std::string qos = "both";
  std::string mode = "both";
  std::string baseline = "both";
  double rate_hz = 30.0;
  bool keep_log = false;
  uint32_t domain = 0;  // 0: a private one from this process id
  // The echo server's role (hidden options; the benchmark starts it).
  bool echo = false;
  bool echo_decode = false;
};

// The frames reader's QoS, as slam_node.cpp sets it.
dds::TopicQos reader_frames_qos(bool live) {
  return live ? dds::TopicQos::live(2) : dds::TopicQos::replay(16);
}

// Our frames writer's. Replay: with 16 samples, as many as the reader's, Fast
// DDS 2.9 blocked write() for the whole max_blocking time (10 s) in about half
// of the echo window runs (~1000 frames/s, one frame in flight); with 17, 32
// or 64 it never did. The depth plays no part in the latency otherwise.
dds::TopicQos writer_frames_qos(bool live) {
  return (live ? dds::TopicQos::live(2) : dds::TopicQos::replay(32))
      .with_liveliness(dds::kFramesLiveliness);
}

double ms_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

// Nearest rank, so that p99 of 200 samples is an observed value (the 2nd worst).
double percentile(std::vector<double> v, double p) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const auto rank = static_cast<size_t>(std::ceil(p / 100.0 * static_cast<double>(v.size())));
  return v[std::clamp<size_t>(rank, 1, v.size()) - 1];
}

double mean(const std::vector<double>& v) {
  if (v.empty()) return std::nan("");
  double sum = 0.0;
  for (double x : v) sum += x;
  return sum / static_cast<double>(v.size());
}

// utime + stime of a process in ms; nullopt once it is gone.
std::optional<double> cpu_ms(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string stat((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // The command name may hold spaces and parentheses: count fields after the last ')'.
  const size_t paren = stat.rfind(')');
  if (paren == std::string::npos || paren + 2 > stat.size()) return std::nullopt;
  std::istringstream fields(stat.substr(paren + 2));
  std::string field;
  unsigned long long utime = 0, stime = 0;
  for (int i = 3; i <= 15 && fields >> field; ++i) {
    if (i == 14) utime = std::stoull(field);
    if (i == 15) stime = std::stoull(field);
  }
  return 1000.0 * static_cast<double>(utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

// Compilers running now: the figures mean little on a machine that is building.
int busy_compilers() {
  int n = 0;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator("/proc", ec)) {
    std::ifstream in(entry.path() / "comm");
    std::string comm;
    if (!std::getline(in, comm)) continue;
    if (comm == "cc1plus" || comm == "cc1" || comm == "ld" || comm == "clang" || comm == "lld") ++n;
  }
  return n;
}

std::string loadavg() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  in >> a >> b >> c;
  return a + " " + b + " " + c;
}

// ------------------------------------------------------------ echo server

// Stands in for slam_server: the same endpoints and QoS, a pose and an ack
// for every frame as soon as it is taken (after decoding it with
// --echo-decode), so what remains of the latency is DDS (plus decoding).
int run_echo(const Options& o) {
  auto participant = dds::Participant::create(o.xml, dds::kProfileOneHost, o.domain);
  if (!participant) {
    std::fprintf(stderr, "echo: %s\n", participant.error().c_str());
    return 1;
  }
  dds::Participant& p = **participant;
  auto frames = FrameSub::create(p, dds::kTopicFrames, reader_frames_qos(o.qos == "live"), 2);
  auto eos_sub = EndSub::create(p, dds::kTopicEndOfStream, dds::TopicQos::latched(1));
  auto poses = PosePub::create(p, dds::kTopicPose, dds::TopicQos::live(8));
  auto acks = AckPub::create(p, dds::kTopicFrameAck, dds::TopicQos::status());
  auto status = StatusPub::create(p, dds::kTopicSlamStatus, dds::TopicQos::status());
  if (!frames || !eos_sub || !poses || !acks || !status) {
    std::fprintf(stderr, "echo: cannot create the DDS endpoints\n");
    return 1;
  }
  rgbd::ProcessStatusRecord record;
  record.process = "pose_latency_echo";
  // The benchmark waits for this sample before it sends a frame.
  if (rgbd::Status s = (*status)->publish(dds::to_msg(record)); !s)
    std::fprintf(stderr, "echo: status: %s\n", s.error().c_str());

  rgbd::StageTimings timings;
  uint64_t consumed = 0;
  std::optional<uint64_t> last_seq;
  std::optional<rgbd_msg::EndOfStream> eos;
  auto last_frame = Clock::now();
  while (!g_stop) {
    if (auto msg = (*frames)->take(20ms)) {
      const uint64_t seq = msg->seq();
      const int64_t stamp_ns = msg->stamp_ns();
      const uint64_t stream_id = msg->stream_id();
      if (o.echo_decode) {
        rgbd::ScopedTimer t(timings, "decode");
        auto encoded = dds::from_msg(std::move(*msg));
        if (!encoded || !rgbd::codec::decode_frame(*encoded))
          std::fprintf(stderr, "echo: frame %llu does not decode\n",
                       static_cast<unsigned long long>(seq));
      }
      rgbd::ScopedTimer t(timings, "publish");
      rgbd_msg::TrackedPose pose;
      pose.seq(seq);
      pose.stamp_ns(stamp_ns);
      pose.pose().orientation().w(1.0);
      pose.status(rgbd_msg::TRACKING_OK);
      pose.keyframe_id(-1);
      if (rgbd::Status s = (*poses)->publish(pose); !s)
        std::fprintf(stderr, "echo: pose %llu: %s\n", static_cast<unsigned long long>(seq),
                     s.error().c_str());
      rgbd_msg::FrameAck ack;
      ack.seq(seq);
      ack.frames_consumed(++consumed);
      ack.accepted(true);
      ack.stream_id(stream_id);
      if (rgbd::Status s = (*acks)->publish(ack); !s)
        std::fprintf(stderr, "echo: ack %llu: %s\n", static_cast<unsigned long long>(seq),
                     s.error().c_str());
      last_seq = seq;
      last_frame = Clock::now();
    }
    if (!eos) {
      if (auto e = (*eos_sub)->take(0ms)) eos = *e;
    }
    if (eos && (eos->frame_count() == 0 || (last_seq && *last_seq >= eos->last_seq()))) break;
    // Lost best-effort frames, or a benchmark that died without a word.
    const auto idle = Clock::now() - last_frame;
    if ((eos && idle > 3s) || idle > 120s) break;
  }
  std::fprintf(stderr, "\n%s\n%s", kNodeTimingsTitle, timings.summary().c_str());
  return 0;
}

// ------------------------------------------------------------ benchmark

// Stamps every pose's arrival against the seq it carries, on a thread of its
// own, so that the publishing thread's sleeps never delay a timestamp.
class PoseClock {
 public:
  PoseClock(std::unique_ptr<PoseSub> sub, size_t frames)
      : sub_(std::move(sub)), arrival_(frames), keyframe_(frames, -1), seen_(frames, false) {
    thread_ = std::thread([this] { loop(); });
  }
  ~PoseClock() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  PoseClock(const PoseClock&) = delete;
  PoseClock& operator=(const PoseClock&) = delete;

  PoseSub& sub() { return *sub_; }

  // Until `count` distinct poses came or none came for `quiet`.
  void wait_for(size_t count, std::chrono::milliseconds quiet) {
    std::unique_lock<std::mutex> lock(mutex_);
    while (received_ < count && !g_stop) {
      const size_t before = received_;
      changed_.wait_for(lock, quiet, [&] { return received_ != before; });
      if (received_ == before) return;
    }
  }
  std::optional<Clock::time_point> arrival(size_t seq) const {
    std::lock_guard<std::mutex> lock(mutex_);
    if (seq >= seen_.size() || !seen_[seq]) return std::nullopt;
    return arrival_[seq];
  }
  // The reference keyframe the pose of `seq` named; -1 without a pose.
  int64_t keyframe(size_t seq) const {
    std::lock_guard<std::mutex> lock(mutex_);
    return seq < keyframe_.size() ? keyframe_[seq] : -1;
  }

 private:
  void loop() {
    while (!stop_) {
      auto pose = sub_->take(20ms);
      if (!pose) continue;
      const auto now = Clock::now();
      {
        std::lock_guard<std::mutex> lock(mutex_);
        const uint64_t seq = pose->seq();
        if (seq < seen_.size() && !seen_[seq]) {
          seen_[seq] = true;
          arrival_[seq] = now;
          keyframe_[seq] = pose->keyframe_id();
          ++received_;
        }
      }
      changed_.notify_all();
    }
  }

  std::unique_ptr<PoseSub> sub_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<Clock::time_point> arrival_;  // guarded by mutex_
  std::vector<int64_t> keyframe_;           // guarded by mutex_
  std::vector<bool> seen_;                  // guarded by mutex_
  size_t received_ = 0;                     // guarded by mutex_
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

struct StageStat {
  long calls = 0;
  double mean_ms = 0.0;
  double max_ms = 0.0;
};

// A StageTimings::summary() table from a server log, found by its title.
std::map<std::string, StageStat> parse_stages(const std::string& log, const std::string& title) {
  std::map<std::string, StageStat> stages;
  const size_t at = log.find(title);
  if (at == std::string::npos) return stages;
  std::istringstream in(log.substr(at));
  std::string line;
  std::getline(in, line);  // title
  std::getline(in, line);  // column names
  while (std::getline(in, line)) {
    // Names may hold spaces ("final solve"): the last four fields are the numbers.
    std::istringstream fields(line);
    std::vector<std::string> tokens;
    for (std::string t; fields >> t;) tokens.push_back(t);
    if (tokens.size() < 5) break;
    const size_t k = tokens.size() - 4;
    char* end = nullptr;
    StageStat s;
    s.calls = std::strtol(tokens[k].c_str(), &end, 10);
    if (*end != '\0') break;
    s.mean_ms = std::strtod(tokens[k + 1].c_str(), nullptr);
    s.max_ms = std::strtod(tokens[k + 2].c_str(), nullptr);
    std::string name = tokens[0];
    for (size_t i = 1; i < k; ++i) name += " " + tokens[i];
    stages[name] = s;
  }
  return stages;
}

struct Run {
  std::string server;  // slam, echo, decode
  std::string mode;    // rate, window
  std::string qos;     // live, replay
  int repetition = 0;
  size_t sent = 0;
  size_t poses = 0;
  std::vector<double> latency_ms;  // frames with a pose, in seq order
  // The same split: frames that made a new keyframe (ORB and guided
  // matching run on those) and the rest.
  std::vector<double> keyframe_latency_ms;
  std::vector<double> other_latency_ms;
  double first_ms = std::nan("");  // seq 0: includes creating the pipeline
  std::vector<double> publish_ms;  // duration of publish() itself
  double max_send_lag_ms = 0.0;    // rate mode: behind the schedule
  double elapsed_s = 0.0;          // first publish to last pose
  size_t ack_timeouts = 0;         // window mode: frames whose ack never came
  double server_cpu_ms = std::nan("");
  double client_cpu_ms = std::nan("");
  std::map<std::string, StageStat> node_stages;
  std::map<std::string, StageStat> frontend_stages;
  long long server_dropped = -1;
  int exit_code = 0;
  std::string error;

  bool same_group(const Run& other) const {
    return server == other.server && mode == other.mode && qos == other.qos;
  }
};

// What the server spent per frame on its node thread, from taking the frame
// to publishing pose and ack (stage means from its log).
double service_ms(const Run& r) {
  double sum = 0.0;
  for (const char* stage : {"convert", "decode", "slam", "publish"}) {
    auto it = r.node_stages.find(stage);
    if (it != r.node_stages.end()) sum += it->second.mean_ms;
  }
  return sum;
}

class Bench {
 public:
  Bench(Options options, std::vector<rgbd_msg::RgbdFrame> frames, fs::path dir)
      : o_(std::move(options)), frames_(std::move(frames)), dir_(std::move(dir)) {}

  Run run(const std::string& server_kind, const std::string& mode, const std::string& qos,
          int repetition) {
    Run r;
    r.server = server_kind;
    r.mode = mode;
    r.qos = qos;
    r.repetition = repetition;
    const std::string tag = server_kind + "_" + mode + "_" + qos + "_" + std::to_string(repetition);
    const std::string log_path = (dir_ / ("server_" + tag + ".log")).string();
    std::vector<std::string> args;
    if (server_kind == "slam") {
      args = {o_.server,      "--dds",
              "--domain",     std::to_string(o_.domain),
              "--dds-xml",    o_.xml,
              "--frames-qos", qos,
              "--trajectory", (dir_ / ("trajectory_" + tag + ".txt")).string()};
      if (!o_.config.empty()) {
        args.push_back("--config");
        args.push_back(o_.config);
      }
    } else {
      std::error_code ec;
      args = {fs::read_symlink("/proc/self/exe", ec).string(),
              "--echo",
              "--domain",
              std::to_string(o_.domain),
              "--dds-xml",
              o_.xml,
              "--qos",
              qos};
      if (server_kind == "decode") args.push_back("--echo-decode");
    }
    rgbd::test::ChildProcess server(args, log_path);
    if (!server.started()) {
      r.error = "cannot start " + args[0];
      return r;
    }
    measure(r, server);
    if (!r.error.empty()) {
      server.signal(SIGTERM);
      server.wait(10s);
    }
    const std::string log = server.output();
    r.node_stages = parse_stages(log, kNodeTimingsTitle);
    r.frontend_stages = parse_stages(log, kFrontendTimingsTitle);
    std::smatch m;
    if (std::regex_search(log, m, std::regex(R"(, (\d+) dropped; published)")))
      r.server_dropped = std::stoll(m[1]);
    if (r.error.empty() && r.exit_code != 0) {
      r.error = "the server exited with " + std::to_string(r.exit_code) +
                (r.exit_code == -1 ? " (killed after the timeout)" : "");
    }
    if (!r.error.empty()) {
      const size_t tail = log.size() > 3000 ? log.size() - 3000 : 0;
      std::fprintf(stderr, "run %s: %s\n--- server log (tail) ---\n%s\n---\n", tag.c_str(),
                   r.error.c_str(), log.substr(tail).c_str());
    }
    return r;
  }

 private:
  void measure(Run& r, rgbd::test::ChildProcess& server) {
    auto participant = dds::Participant::create(o_.xml, dds::kProfileOneHost, o_.domain);
    if (!participant) {
      r.error = participant.error();
      return;
    }
    dds::Participant& p = **participant;
    const bool live = r.qos == "live";
    auto frames = FramePub::create(p, dds::kTopicFrames, writer_frames_qos(live));
    auto end = EndPub::create(p, dds::kTopicEndOfStream, dds::TopicQos::latched(1));
    auto acks = AckSub::create(p, dds::kTopicFrameAck, dds::TopicQos::status());
    auto status = StatusSub::create(p, dds::kTopicSlamStatus, dds::TopicQos::status());
    // A deep queue: a slow take() must show up as latency, never as a lost pose.
    auto pose_sub = PoseSub::create(p, dds::kTopicPose, dds::TopicQos::live(64), 1024);
    if (!frames || !end || !acks || !status || !pose_sub) {
      r.error = "cannot create the benchmark's DDS endpoints";
      return;
    }
    PoseClock poses(std::move(pose_sub.value()), frames_.size());

    // Our frames writer matched says the server can read; the server's
    // transient-local status reaching us says it has discovered our readers
    // too, so that seq 0's pose is not sent before the server knows us.
    const auto deadline = Clock::now() + 30s;
    auto left = [&] {
      return std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    };
    if (!(*frames)->wait_for_matched(1, left()) || !poses.sub().wait_for_matched(1, left()) ||
        !(*acks)->wait_for_matched(1, left()) || !(*status)->take(left())) {
      r.error = "the server did not match within 30 s";
      return;
    }

    const size_t n = frames_.size();
    std::vector<Clock::time_point> sent_at(n);
    const std::optional<double> server_cpu0 = cpu_ms(server.pid());
    const std::optional<double> client_cpu0 = cpu_ms(::getpid());
    const auto t0 = Clock::now();
    // An integer schedule from t0: a late frame does not shift later ones.
    const auto period = std::chrono::nanoseconds(static_cast<int64_t>(1e9 / o_.rate_hz));
    const bool window = r.mode == "window";
    for (size_t i = 0; i < n && !g_stop; ++i) {
      if (!window) {
        const auto due = t0 + period * static_cast<int64_t>(i);
        std::this_thread::sleep_until(due);
        r.max_send_lag_ms = std::max(r.max_send_lag_ms, ms_between(due, Clock::now()));
      }
      sent_at[i] = Clock::now();
      const rgbd::Status published = (*frames)->publish(frames_[i]);
      r.publish_ms.push_back(ms_between(sent_at[i], Clock::now()));
      if (!published) {
        // More than one reader means someone else shares the domain (--domain).
        r.error = "publish of frame " + std::to_string(i) + ": " + published.error() + " (" +
                  std::to_string((*frames)->matched_count()) + " frame readers matched)";
        return;
      }
      ++r.sent;
      // A best-effort frame that was lost has no ack: give up on it soon.
      if (window && !wait_for_ack(**acks, i, live ? 2s : 30s)) ++r.ack_timeouts;
    }
    poses.wait_for(r.sent, 3s);
    const auto t_end = Clock::now();
    const std::optional<double> server_cpu1 = cpu_ms(server.pid());
    const std::optional<double> client_cpu1 = cpu_ms(::getpid());
    if (server_cpu0 && server_cpu1) r.server_cpu_ms = *server_cpu1 - *server_cpu0;
    if (client_cpu0 && client_cpu1) r.client_cpu_ms = *client_cpu1 - *client_cpu0;

    Clock::time_point last = t0;
    int64_t newest_keyframe = -1;
    for (size_t i = 0; i < r.sent; ++i) {
      if (auto at = poses.arrival(i)) {
        const double ms = ms_between(sent_at[i], *at);
        r.latency_ms.push_back(ms);
        if (i == 0) r.first_ms = ms;
        last = std::max(last, *at);
        // Keyframe ids only grow; a frame naming an older one re-localised instead.
        const int64_t keyframe = poses.keyframe(i);
        (keyframe > newest_keyframe ? r.keyframe_latency_ms : r.other_latency_ms).push_back(ms);
        newest_keyframe = std::max(newest_keyframe, keyframe);
      }
    }
    r.poses = r.latency_ms.size();
    r.elapsed_s = std::chrono::duration<double>((r.poses ? last : t_end) - t0).count();

    rgbd_msg::EndOfStream eos;
    eos.frame_count(r.sent);
    eos.last_seq(r.sent ? r.sent - 1 : 0);
    if (rgbd::Status s = (*end)->publish(eos); !s) {
      r.error = "end of stream: " + s.error();
      return;
    }
    // The final solve runs before exit; a minute is many times what it takes.
    r.exit_code = server.wait(60s);
  }

  // The ack of `seq` (or a later one); false on timeout.
  static bool wait_for_ack(AckSub& acks, uint64_t seq, std::chrono::milliseconds timeout) {
    const auto deadline = Clock::now() + timeout;
    while (!g_stop) {
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
      if (left.count() <= 0) return false;
      auto ack = acks.take(left);
      if (ack && ack->seq() >= seq) return true;
    }
    return false;
  }

  Options o_;
  std::vector<rgbd_msg::RgbdFrame> frames_;
  fs::path dir_;
};

// All repetitions of one server, mode and QoS as one run.
Run pool(const std::vector<Run>& runs, const Run& like) {
  Run pooled = like;
  pooled.first_ms = std::nan("");
  pooled.sent = pooled.poses = 0;
  pooled.latency_ms.clear();
  pooled.keyframe_latency_ms.clear();
  pooled.other_latency_ms.clear();
  pooled.server_cpu_ms = pooled.client_cpu_ms = pooled.elapsed_s = 0.0;
  pooled.node_stages.clear();
  auto append = [](std::vector<double>& to, const std::vector<double>& from) {
    to.insert(to.end(), from.begin(), from.end());
  };
  for (const Run& g : runs) {
    if (!g.same_group(like)) continue;
    pooled.sent += g.sent;
    pooled.poses += g.poses;
    append(pooled.latency_ms, g.latency_ms);
    append(pooled.keyframe_latency_ms, g.keyframe_latency_ms);
    append(pooled.other_latency_ms, g.other_latency_ms);
    pooled.server_cpu_ms += g.server_cpu_ms;
    pooled.client_cpu_ms += g.client_cpu_ms;
    pooled.elapsed_s += g.elapsed_s;
    for (const auto& [name, s] : g.node_stages) {
      StageStat& p = pooled.node_stages[name];
      const double calls = static_cast<double>(p.calls + s.calls);
      p.mean_ms = calls > 0 ? (p.mean_ms * static_cast<double>(p.calls) +
                               s.mean_ms * static_cast<double>(s.calls)) /
                                  calls
                            : 0.0;
      p.calls += s.calls;
      p.max_ms = std::max(p.max_ms, s.max_ms);
    }
  }
  return pooled;
}

// "-" for what a run does not have (the echo server makes no keyframes).
std::string ms_cell(double ms) {
  if (std::isnan(ms)) return "-";
  char cell[32];
  std::snprintf(cell, sizeof(cell), "%.1f", ms);
  return cell;
}

void print_latency_row(const char* label, const Run& r) {
  const double frames = static_cast<double>(r.sent);
  const auto& lat = r.latency_ms;
  std::printf(
      "%-6s %-6s %-6s %-3s %5zu/%-5zu %6.1f %6.1f %6.1f %6.1f %6.1f %6s %6.1f %7.1f %7.1f "
      "%6.1f\n",
      r.server.c_str(), r.mode.c_str(), r.qos.c_str(), label, r.poses, r.sent, percentile(lat, 50),
      percentile(lat, 95), percentile(lat, 99), percentile(lat, 100), mean(lat),
      ms_cell(r.first_ms).c_str(), service_ms(r), r.server_cpu_ms / frames,
      r.client_cpu_ms / frames, r.elapsed_s > 0 ? static_cast<double>(r.poses) / r.elapsed_s : 0.0);
}

void print_split_row(const char* label, const Run& r) {
  std::printf("%-6s %-6s %-6s %-3s %9zu %6s %6s %8zu %6s %6s %6s\n", r.server.c_str(),
              r.mode.c_str(), r.qos.c_str(), label, r.keyframe_latency_ms.size(),
              ms_cell(percentile(r.keyframe_latency_ms, 50)).c_str(),
              ms_cell(percentile(r.keyframe_latency_ms, 100)).c_str(), r.other_latency_ms.size(),
              ms_cell(percentile(r.other_latency_ms, 50)).c_str(),
              ms_cell(percentile(r.other_latency_ms, 95)).c_str(),
              ms_cell(percentile(r.other_latency_ms, 100)).c_str());
}

std::string stage_cell(const Run& r, const char* name) {
  auto it = r.node_stages.find(name);
  if (it == r.node_stages.end()) return "-";
  char cell[32];
  std::snprintf(cell, sizeof(cell), "%.2f / %.1f", it->second.mean_ms, it->second.max_ms);
  return cell;
}

// Each run's row and, with repetitions, the pooled row after its group.
template <typename PrintRow>
void print_rows(const std::vector<Run>& runs, bool pooled, PrintRow print_row) {
  for (size_t i = 0; i < runs.size(); ++i) {
    print_row(std::to_string(runs[i].repetition).c_str(), runs[i]);
    const bool last_of_group = i + 1 == runs.size() || !runs[i + 1].same_group(runs[i]);
    if (pooled && last_of_group) print_row("all", pool(runs, runs[i]));
  }
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  CLI::App app{
      "Publish-to-pose latency of slam_server --dds on one host: real fr1 frames at a fixed "
      "rate and one at a time (window 1), with DDS-only baselines."};
  app.add_option("--dataset", o.dataset, "TUM RGB-D folder")->capture_default_str();
  app.add_option("--frames", o.frames, "frames per run (at most the folder's)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--repetitions", o.repetitions, "runs of each server, mode and QoS")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--qos", o.qos, "frames QoS")
      ->check(CLI::IsMember({"live", "replay", "both"}))
      ->capture_default_str();
  app.add_option("--mode", o.mode, "rate: fixed schedule; window: next frame after the ack")
      ->check(CLI::IsMember({"rate", "window", "both"}))
      ->capture_default_str();
  app.add_option("--baseline", o.baseline,
                 "also run an echo server in slam_server's place: echo (DDS only), decode "
                 "(DDS + decoding), both, none")
      ->check(CLI::IsMember({"none", "echo", "decode", "both"}))
      ->capture_default_str();
  app.add_option("--rate", o.rate_hz, "frames per second of the rate mode")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--dds-xml", o.xml, "Fast DDS profiles")->capture_default_str();
  app.add_option("--domain", o.domain, "DDS domain (0: a private one from the process id)");
  app.add_option("--server", o.server, "slam_server binary")->capture_default_str();
  app.add_option("--config", o.config, "slam_server --config (default: its built-in)");
  app.add_flag("--keep-log", o.keep_log, "keep the server logs and trajectories, print where");
  app.add_flag("--echo", o.echo, "run as the echo server (the benchmark starts it)")->group("");
  app.add_flag("--echo-decode", o.echo_decode, "echo server: decode every frame")->group("");
  CLI11_PARSE(app, argc, argv);
  rgbd::set_log_level("warn");
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  if (o.echo) return run_echo(o);

  // Encoded once, outside every measurement, as the agent would send them.
  auto source = rgbd::TumFolderSource::open(o.dataset);
  if (!source) {
    std::fprintf(stderr, "pose_latency_benchmark: %s\n", source.error().c_str());
    return 2;
  }
  const rgbd::CameraIntrinsics camera = (*source)->camera();
  std::vector<rgbd_msg::RgbdFrame> frames;
  double bytes = 0.0;
  while (frames.size() < o.frames) {
    rgbd::SourceItem item = (*source)->next();
    if (item.kind == rgbd::SourceItem::Kind::kEnd) break;
    if (item.kind != rgbd::SourceItem::Kind::kFrame) continue;
    item.frame.sequence = frames.size();
    auto encoded = rgbd::codec::encode_frame(item.frame, camera, {}, "fr1");
    if (!encoded) {
      std::fprintf(stderr, "pose_latency_benchmark: %s\n", encoded.error().c_str());
      return 2;
    }
    bytes += static_cast<double>(encoded->color.size() + encoded->depth.size());
    frames.push_back(dds::to_msg(std::move(*encoded)));
  }
  if (frames.empty()) {
    std::fprintf(stderr, "pose_latency_benchmark: no frame in %s\n", o.dataset.c_str());
    return 2;
  }
  if (frames.size() < o.frames)
    std::fprintf(stderr, "pose_latency_benchmark: the folder has only %zu frames\n", frames.size());

  if (o.domain == 0) o.domain = dds::testing::private_domain("pose_latency_benchmark");
  const fs::path dir = fs::temp_directory_path() / ("pose_latency_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::printf("dataset: %s, %zu frames, JPEG + zstd, mean %.0f KB/frame\n", o.dataset.c_str(),
              frames.size(), bytes / static_cast<double>(frames.size()) / 1024.0);
  std::printf("server: %s, DDS domain %u, profile %s\n", o.server.c_str(), o.domain, o.xml.c_str());
  std::printf("machine: %u cores, load %s, %d compiler processes running at start\n",
              std::thread::hardware_concurrency(), loadavg().c_str(), busy_compilers());
  std::fflush(stdout);

  std::vector<std::string> servers = {"slam"}, modes, qoses;
  for (const char* b : {"echo", "decode"})
    if (o.baseline == "both" || o.baseline == b) servers.push_back(b);
  for (const char* m : {"rate", "window"})
    if (o.mode == "both" || o.mode == m) modes.push_back(m);
  for (const char* q : {"live", "replay"})
    if (o.qos == "both" || o.qos == q) qoses.push_back(q);

  Bench bench(o, std::move(frames), dir);
  std::vector<Run> runs;
  bool failed = false;
  for (const auto& server : servers) {
    for (const auto& mode : modes) {
      for (const auto& qos : qoses) {
        for (int rep = 1; rep <= o.repetitions && !g_stop; ++rep) {
          std::fprintf(stderr, "run: %s server, %s, %s QoS, repetition %d\n", server.c_str(),
                       mode.c_str(), qos.c_str(), rep);
          runs.push_back(bench.run(server, mode, qos, rep));
          failed = failed || !runs.back().error.empty();
        }
      }
    }
  }
  const bool pooled = o.repetitions > 1;

  std::printf(
      "\nlatency: just before publish() to the arrival of that seq on slam/pose, ms.\n"
      "rate: one frame every %.1f ms; window: the next frame after the previous ack.\n"
      "svc: the server's node thread per frame, ms (means of convert + decode + slam + publish\n"
      "from its log); mean - svc is DDS both ways and waiting. cpu: utime + stime per frame, ms.\n"
      "server slam: slam_server; echo: pose + ack at once; decode: the same after decoding.\n\n",
      1000.0 / o.rate_hz);
  std::printf("%-6s %-6s %-6s %-3s %11s %6s %6s %6s %6s %6s %6s %6s %7s %7s %6s\n", "server",
              "mode", "qos", "rep", "poses/sent", "p50", "p95", "p99", "max", "mean", "seq 0",
              "svc", "srv cpu", "cli cpu", "pose/s");
  print_rows(runs, pooled, print_latency_row);

  std::printf("\nlatency of frames that made a keyframe and of the others, ms:\n");
  std::printf("%-6s %-6s %-6s %-3s %9s %6s %6s %8s %6s %6s %6s\n", "server", "mode", "qos", "rep",
              "keyframes", "p50", "max", "others", "p50", "p95", "max");
  print_rows(runs, pooled, print_split_row);

  std::printf(
      "\nserver node thread, mean / max ms per frame; dropped by the server; the benchmark's "
      "publish()\ncall, ms; rate mode: worst lag behind the schedule, ms:\n");
  std::printf("%-6s %-6s %-6s %-3s %11s %12s %13s %12s %7s %7s %7s %7s\n", "server", "mode", "qos",
              "rep", "convert", "decode", "slam", "publish", "dropped", "pub p50", "pub max",
              "lag max");
  for (const Run& r : runs) {
    const std::string dropped = r.server_dropped < 0 ? "-" : std::to_string(r.server_dropped);
    std::printf("%-6s %-6s %-6s %-3d %11s %12s %13s %12s %7s %7.2f %7.2f %7.1f\n", r.server.c_str(),
                r.mode.c_str(), r.qos.c_str(), r.repetition, stage_cell(r, "convert").c_str(),
                stage_cell(r, "decode").c_str(), stage_cell(r, "slam").c_str(),
                stage_cell(r, "publish").c_str(), dropped.c_str(), percentile(r.publish_ms, 50),
                percentile(r.publish_ms, 100), r.max_send_lag_ms);
  }
  for (const Run& r : runs) {
    if (r.ack_timeouts > 0)
      std::printf("%s %s %s rep %d: %zu frames without an ack (lost best-effort frames)\n",
                  r.server.c_str(), r.mode.c_str(), r.qos.c_str(), r.repetition, r.ack_timeouts);
  }
  for (auto it = runs.rbegin(); it != runs.rend(); ++it) {
    if (it->frontend_stages.empty()) continue;
    std::printf("\nSLAM front-end stages, last slam_server run (%s, %s), mean / max ms per call:\n",
                it->mode.c_str(), it->qos.c_str());
    for (const auto& [name, s] : it->frontend_stages)
      std::printf("  %-26s %6ld calls %8.2f / %7.1f\n", name.c_str(), s.calls, s.mean_ms, s.max_ms);
    break;
  }

  std::printf("\n");
  std::vector<Run> paced;
  for (const Run& r : runs)
    if (r.server == "slam" && r.mode == "rate" && r.error.empty()) paced.push_back(r);
  print_rows(paced, pooled, [&](const char* label, const Run& r) {
    // A frame without a pose never reached the user: it counts against the goal.
    const double p95 = percentile(r.latency_ms, 95);
    const size_t missing = r.sent - r.poses;
    std::printf("goal p95 <= 30 ms at %.0f Hz, %s rep %s: %s (p95 %.1f ms%s)\n", o.rate_hz,
                r.qos.c_str(), label, p95 <= 30.0 && missing == 0 ? "met" : "NOT met", p95,
                missing ? (", " + std::to_string(missing) + " frames without a pose").c_str() : "");
  });
  std::printf("machine at the end: load %s, %d compiler processes running\n", loadavg().c_str(),
              busy_compilers());

  if (o.keep_log) {
    std::printf("server logs and trajectories kept in %s\n", dir.c_str());
  } else {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
  // Killed or crashed runs leave segments behind; only unused ones are removed.
  if (std::system("fastdds shm clean >/dev/null 2>&1") != 0)
    std::fprintf(stderr, "pose_latency_benchmark: fastdds shm clean failed\n");
  if (g_stop) return 130;
  return failed ? 1 : 0;
}
