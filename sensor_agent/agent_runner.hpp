#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <map>
#include <optional>
#include <string>

#include "common/process_status.hpp"
#include "common/result.hpp"
#include "common/timing.hpp"
#include "sensor_agent/agent_config.hpp"
#include "sensor_agent/frame_link.hpp"
#include "sensor_agent/frame_producer.hpp"

namespace rgbd::agent {

class RecordingWriter;

// Process CPU time (every thread: sources, encoders, DDS), seconds.
double process_cpu_seconds();

// What one run did, for the final report and the status topic.
struct AgentStats {
  uint64_t frames_read = 0;  // items taken from the source, good or bad
  uint64_t frames_sent = 0;
  uint64_t frames_bad = 0;
  uint64_t dropped = 0;  // live QoS: frames whose publish failed
  std::map<std::string, uint64_t> bad_by_reason;
  uint64_t color_bytes = 0;
  uint64_t depth_bytes = 0;
  std::optional<uint64_t> last_seq;
  uint64_t stale_acks = 0;  // acks for frames this run never sent (an older run's)
  // Frames a consumer acknowledged on rgbd/frame_ack (slam_server acks each
  // frame it took, accepted or refused); the rest never reached one.
  uint64_t frames_acked = 0;
  uint64_t consumer_silences = 0;  // times the acks stopped while frames went out
  double wall_s = 0.0;             // from the first read to the end of the flush
  double cpu_s = 0.0;              // process CPU over the same span
  double cpu_user_s = 0.0;         // the same split by getrusage
  double cpu_system_s = 0.0;
  double startup_cpu_s = 0.0;  // process CPU before streaming (opening the source, DDS)
  std::string stop_reason;     // "end of the source", "max_frames reached", "stopped by signal"

  uint64_t frames_unacked() const {
    return frames_sent > frames_acked ? frames_sent - frames_acked : 0;
  }
  double fps() const { return wall_s > 0 ? frames_sent / wall_s : 0.0; }
  double cpu_ms_per_frame() const { return frames_sent ? 1e3 * cpu_s / frames_sent : 0.0; }
  // Share of one core the agent used at the frame rate it achieved.
  double cpu_percent_of_core() const { return wall_s > 0 ? 100.0 * cpu_s / wall_s : 0.0; }
  double megabytes_per_s() const {
    return wall_s > 0 ? static_cast<double>(color_bytes + depth_bytes) / 1e6 / wall_s : 0.0;
  }
};

// The agent's loop, free of DDS: producer -> pacing -> link (+ recording),
// with counters, periodic status and progress, and the end-of-stream
// handshake. One thread; `stop` (set from a signal handler) ends the stream
// cleanly.
class AgentRunner {
 public:
  struct Options {
    Pace pace = Pace::kRecorded;
    bool replay = true;  // the frames go reliable: wait for a subscriber first, flush at the end
    int ack_window = 4;
    std::chrono::milliseconds ack_timeout{10'000};
    std::chrono::milliseconds match_timeout{30'000};  // 0 = do not wait
    std::chrono::milliseconds finish_timeout{30'000};
    double status_period_s = 1.0;
    double progress_period_s = 2.0;
    uint64_t max_frames = 0;   // 0 = no limit
    uint64_t start_frame = 0;  // source frames skipped before the first one sent
  };
  static Options options_from(const AgentConfig& config);

  AgentRunner(const Options& options, FrameProducer& producer, FrameLink& link,
              RecordingWriter* recording, const std::atomic<bool>* stop);

  // Streams until the source ends, max_frames, or stop; then sends the end of
  // stream and the last status and closes the recording. A failure (no
  // subscriber, no acks, a reliable publish that timed out, the recording)
  // is a runtime failure; stats() holds what was done either way.
  Status run();

  const AgentStats& stats() const { return stats_; }
  const StageTimings& stages() const { return stages_; }
  // The final report: counters, bad frames by reason, bytes, rates, CPU, stages.
  std::string summary() const;
  ProcessStatusRecord status_record() const;

 private:
  using Clock = std::chrono::steady_clock;

  Status stream();
  Status finish(bool stopped);
  Status wait_for_window(uint64_t seq);
  void take_ack(const FrameAckInfo& ack, uint64_t sent);
  // Takes every ack already received, without waiting: the link's queue of
  // acks is unbounded, so every pace must drain it.
  void drain_acks();
  // One past the last sequence sent: acks at or beyond it are an older run's.
  uint64_t sent_bound() const { return stats_.last_seq ? *stats_.last_seq + 1 : 0; }
  // "no acknowledgement for 2.0 s (last: frame 9)" when a consumer went silent.
  std::string consumer_silence_text() const;
  // Sleeps until `deadline` in short slices; false when stop was requested.
  bool sleep_until(Clock::time_point deadline);
  // Status and progress when due.
  void tick();
  bool stop_requested() const { return stop_ != nullptr && stop_->load(); }

  Options options_;
  FrameProducer& producer_;
  FrameLink& link_;
  RecordingWriter* recording_;
  const std::atomic<bool>* stop_;
  AgentStats stats_;
  StageTimings stages_;

  std::optional<uint64_t> last_acked_;
  std::optional<uint64_t> first_seq_;    // of the first frame sent (reliable pace)
  Clock::time_point last_ack_progress_;  // when last_acked_ last advanced
  std::optional<Clock::time_point> start_;
  double start_cpu_ = 0.0;
  double start_user_s_ = 0.0;
  double start_system_s_ = 0.0;
  Clock::time_point pace_anchor_;  // recorded pace: when the first frame went out
  std::optional<int64_t> first_stamp_ns_;
  Clock::time_point next_status_;
  Clock::time_point next_progress_;
  // Progress interval bookkeeping.
  Clock::time_point progress_mark_;
  double progress_cpu_mark_ = 0.0;
  uint64_t progress_frames_mark_ = 0;
  uint64_t progress_bytes_mark_ = 0;
  bool warned_lag_ = false;
  bool consumer_silent_ = false;
  std::optional<size_t> subscribers_seen_;
};

}  // namespace rgbd::agent
