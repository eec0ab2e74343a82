#include "sensor_agent/agent_runner.hpp"

#include <sys/resource.h>
#include <time.h>

#include <algorithm>
#include <cinttypes>
#include <cstdio>
#include <thread>

#include "common/logging.hpp"
#include "common/timing.hpp"
#include "sensor_agent/recording/recording.hpp"

namespace rgbd::agent {

namespace {

using std::chrono::duration;
using std::chrono::milliseconds;

std::shared_ptr<spdlog::logger> logger() {
  return get_logger("agent");
}

// Bad frames are logged in full this many times; after that only counted.
constexpr uint64_t kLoggedBadFrames = 10;
// Longest single sleep, so that a signal ends a wait promptly.
constexpr milliseconds kSleepSlice{50};
// A stop by signal, or a stream that failed, flushes no longer than this:
// the user wants out, or the consumer is not taking frames anyway.
constexpr milliseconds kStopFlushTimeout{2000};
// A consumer that acknowledged frames and then none for this long while
// frames go out is reported as gone (killed, hung, unplugged); the camera
// rate (30 Hz) gives about 60 unacknowledged frames by then.
constexpr milliseconds kConsumerSilence{2000};
// At the end of a paced-by-the-clock stream, how long the last acks may take
// (the consumer still works through its reader's history).
constexpr milliseconds kLastAcksTimeout{1000};

double seconds(std::chrono::steady_clock::duration d) {
  return duration<double>(d).count();
}

milliseconds to_ms(double s) {
  return milliseconds(static_cast<int64_t>(s * 1000.0 + 0.5));
}

std::string seconds_text(milliseconds ms) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f s", static_cast<double>(ms.count()) / 1000.0);
  return text;
}

struct RusageSplit {
  double user_s = 0.0;
  double system_s = 0.0;
};

RusageSplit rusage_now() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  RusageSplit r;
  r.user_s = static_cast<double>(usage.ru_utime.tv_sec) + usage.ru_utime.tv_usec / 1e6;
  r.system_s = static_cast<double>(usage.ru_stime.tv_sec) + usage.ru_stime.tv_usec / 1e6;
  return r;
}

}  // namespace

double process_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + ts.tv_nsec / 1e9;
}

AgentRunner::Options AgentRunner::options_from(const AgentConfig& config) {
  Options o;
  o.pace = config.pace_value();
  // A live camera is its own clock: sleeping on its stamps would only add
  // latency whenever the device clock runs ahead of ours.
  if (o.pace == Pace::kRecorded && config.source_spec().is_live()) o.pace = Pace::kMax;
  o.replay = config.effective_qos() == QosChoice::kReplay;
  o.ack_window = config.ack_window;
  o.ack_timeout = to_ms(config.ack_timeout_s);
  o.match_timeout = to_ms(config.match_timeout_s);
  o.finish_timeout = to_ms(config.finish_timeout_s);
  o.status_period_s = config.status_period_s;
  o.progress_period_s = config.progress_period_s;
  o.max_frames = config.max_frames;
  o.start_frame = config.start_frame;
  return o;
}

AgentRunner::AgentRunner(const Options& options, FrameProducer& producer, FrameLink& link,
                         RecordingWriter* recording, const std::atomic<bool>* stop)
    : options_(options), producer_(producer), link_(link), recording_(recording), stop_(stop) {}

ProcessStatusRecord AgentRunner::status_record() const {
  ProcessStatusRecord r;
  r.process = "sensor_agent";
  r.stamp_ns = unix_time_ns();
  r.frames_in = stats_.frames_read;
  r.frames_out = stats_.frames_sent;
  r.dropped = stats_.dropped;
  r.rejected = stats_.bad_by_reason;
  return r;
}

Status AgentRunner::run() {
  stats_.startup_cpu_s = process_cpu_seconds();
  Status streamed = stream();
  if (!streamed) stats_.stop_reason = "failed";
  const bool stopped = stop_requested();
  Status finished = finish(stopped || !streamed);
  if (start_) {
    stats_.wall_s = seconds(Clock::now() - *start_);
    stats_.cpu_s = process_cpu_seconds() - start_cpu_;
    const RusageSplit usage_end = rusage_now();
    stats_.cpu_user_s = usage_end.user_s - start_user_s_;
    stats_.cpu_system_s = usage_end.system_s - start_system_s_;
  }
  if (!streamed) return streamed;
  return finished;
}

Status AgentRunner::stream() {
  if (options_.replay && options_.match_timeout.count() > 0) {
    logger()->info("waiting up to {:.1f} s for a frame subscriber",
                   options_.match_timeout.count() / 1000.0);
    const auto deadline = Clock::now() + options_.match_timeout;
    // In slices, so that a signal is not ignored for the whole match timeout.
    while (!link_.wait_for_subscriber(std::min(milliseconds(200), options_.match_timeout))) {
      if (stop_requested()) {
        stats_.stop_reason = "stopped by signal";
        return Status::success();
      }
      if (Clock::now() >= deadline)
        return Status::failure("no subscriber for the frames within " +
                               seconds_text(options_.match_timeout) +
                               " (is the consumer running on the same DDS domain and "
                               "profile? match_timeout_s 0 does not wait)");
    }
    logger()->info("{} frame subscriber(s) matched", link_.subscribers());
  }

  if (options_.start_frame > 0) {
    logger()->info("skipping the source's first {} frames", options_.start_frame);
    StageTimings skipped;
    for (uint64_t i = 0; i < options_.start_frame; ++i) {
      if (stop_requested()) {
        stats_.stop_reason = "stopped by signal";
        return Status::success();
      }
      if (producer_.next(skipped).kind == ProducedItem::Kind::kEnd)
        return Status::failure("the source ended within the " +
                               std::to_string(options_.start_frame) + " frames to skip");
    }
  }

  start_ = Clock::now();
  start_cpu_ = process_cpu_seconds();
  stats_.startup_cpu_s = start_cpu_;
  const RusageSplit usage = rusage_now();
  start_user_s_ = usage.user_s;
  start_system_s_ = usage.system_s;
  next_status_ = *start_;
  next_progress_ = *start_ + to_ms(options_.progress_period_s);
  progress_mark_ = *start_;
  progress_cpu_mark_ = start_cpu_;
  last_ack_progress_ = *start_;

  for (;;) {
    if (stop_requested()) {
      stats_.stop_reason = "stopped by signal";
      return Status::success();
    }
    if (options_.max_frames > 0 && stats_.frames_sent >= options_.max_frames) {
      stats_.stop_reason = "max_frames reached";
      return Status::success();
    }
    tick();
    ProducedItem item = producer_.next(stages_);
    if (item.kind == ProducedItem::Kind::kEnd) {
      stats_.stop_reason = "end of the source";
      return Status::success();
    }
    ++stats_.frames_read;
    if (item.kind == ProducedItem::Kind::kBad) {
      ++stats_.frames_bad;
      const std::string reason = bad_frame_reason(item.error);
      ++stats_.bad_by_reason[reason];
      if (stats_.frames_bad <= kLoggedBadFrames)
        logger()->warn("bad frame skipped ({}): {}", reason, item.error);
      else
        logger()->debug("bad frame skipped ({}): {}", reason, item.error);
      continue;
    }
    codec::EncodedFrame& frame = item.frame;

    if (options_.pace == Pace::kRecorded) {
      if (!first_stamp_ns_) {
        first_stamp_ns_ = frame.stamp_ns;
        // The schedule starts with the first frame sent, not at start-up.
        pace_anchor_ = Clock::now();
      }
      const auto due = pace_anchor_ + std::chrono::nanoseconds(frame.stamp_ns - *first_stamp_ns_);
      const auto now = Clock::now();
      if (due > now) {
        ScopedTimer timer(stages_, "pace_wait");
        if (!sleep_until(due)) {
          stats_.stop_reason = "stopped by signal";
          return Status::success();
        }
      } else if (!warned_lag_ && now - due > std::chrono::seconds(1)) {
        warned_lag_ = true;
        logger()->warn("{:.1f} s behind the recorded rate (the source or the consumer is slower)",
                       seconds(now - due));
      }
    } else if (options_.pace == Pace::kReliable) {
      ScopedTimer timer(stages_, "ack_wait");
      if (Status s = wait_for_window(frame.sequence); !s) return s;
      if (stop_requested()) {
        stats_.stop_reason = "stopped by signal";
        return Status::success();
      }
    }

    Status sent = [&] {
      ScopedTimer timer(stages_, "publish");
      return link_.send(frame);
    }();
    if (!sent) {
      drain_acks();
      if (options_.replay)
        return Status::failure("publishing frame " + std::to_string(frame.sequence) +
                               " failed: " + sent.error() + consumer_silence_text());
      ++stats_.dropped;
      logger()->debug("live frame {} not published: {}", frame.sequence, sent.error());
      continue;
    }
    ++stats_.frames_sent;
    stats_.last_seq = frame.sequence;
    stats_.color_bytes += frame.color.size();
    stats_.depth_bytes += frame.depth.size();
    if (recording_ != nullptr) {
      ScopedTimer timer(stages_, "record");
      if (Status s = recording_->append(frame); !s)
        return Status::failure("recording frame " + std::to_string(frame.sequence) +
                               " failed: " + s.error());
    }
  }
}

void AgentRunner::take_ack(const FrameAckInfo& ack, uint64_t sent) {
  // A status-QoS topic hands a late joiner the newest sample of an earlier
  // run: an ack for a frame not sent yet cannot be ours.
  if (ack.seq >= sent) {
    ++stats_.stale_acks;
    logger()->debug("ignored an ack for frame {} (only {} sent): an earlier run's", ack.seq, sent);
    return;
  }
  if (!last_acked_ || ack.seq > *last_acked_) {
    last_acked_ = ack.seq;
    const Clock::time_point previous = last_ack_progress_;
    last_ack_progress_ = Clock::now();
    ++stats_.frames_acked;
    if (consumer_silent_) {
      consumer_silent_ = false;
      logger()->info("the consumer acknowledges frames again (frame {}) after {:.1f} s", ack.seq,
                     seconds(last_ack_progress_ - previous));
    }
  }
}

void AgentRunner::drain_acks() {
  while (auto ack = link_.next_ack(milliseconds(0))) take_ack(*ack, sent_bound());
}

std::string AgentRunner::consumer_silence_text() const {
  if (stats_.frames_acked == 0) return {};
  char text[128];
  std::snprintf(text, sizeof text,
                " (no acknowledgement from the consumer for %.1f s; last: frame %" PRIu64 ")",
                seconds(Clock::now() - last_ack_progress_), last_acked_.value_or(0));
  return text;
}

Status AgentRunner::wait_for_window(uint64_t seq) {
  // Frames first_seq_ .. seq-1 are out (the first one sent need not be 0:
  // --start-frame); those after last_acked_ are in flight.
  if (!first_seq_) first_seq_ = seq;
  const auto in_flight = [&] { return last_acked_ ? seq - *last_acked_ - 1 : seq - *first_seq_; };
  const uint64_t window = static_cast<uint64_t>(options_.ack_window);
  while (auto ack = link_.next_ack(milliseconds(0))) take_ack(*ack, seq);
  while (in_flight() >= window) {
    if (stop_requested()) return Status::success();
    tick();
    if (auto ack = link_.next_ack(kSleepSlice)) {
      take_ack(*ack, seq);
      continue;
    }
    if (Clock::now() - last_ack_progress_ > options_.ack_timeout) {
      const std::string acked = last_acked_ ? "frame " + std::to_string(*last_acked_) : "none";
      return Status::failure(
          "no frame acknowledgement for " + seconds_text(options_.ack_timeout) + " with " +
          std::to_string(in_flight()) + " frames in flight (last acknowledged: " + acked + ", " +
          std::to_string(seq) +
          " sent): pace 'reliable' needs a consumer that publishes rgbd/frame_ack "
          "(slam_server does); use --pace recorded or max otherwise");
    }
  }
  return Status::success();
}

Status AgentRunner::finish(bool stopped) {
  Status result = Status::success();
  // Reliable pace: the end goes out once the consumer has taken every frame,
  // so that it never sees the end before the last frame's turn.
  // The other paces wait briefly too, once a consumer acked: the count of
  // unacknowledged frames would otherwise include the last few in its queue.
  const bool reliable = options_.pace == Pace::kReliable;
  if (!stopped && stats_.last_seq && (reliable || (stats_.frames_acked > 0 && !consumer_silent_))) {
    ScopedTimer timer(stages_, "ack_wait");
    const uint64_t sent = *stats_.last_seq + 1;
    const milliseconds timeout = reliable ? options_.ack_timeout : kLastAcksTimeout;
    const Clock::time_point wait_start = Clock::now();
    while (!last_acked_ || *last_acked_ < *stats_.last_seq) {
      if (stop_requested()) break;
      if (auto ack = link_.next_ack(kSleepSlice)) {
        take_ack(*ack, sent);
        continue;
      }
      const Clock::time_point since =
          reliable ? last_ack_progress_ : std::max(last_ack_progress_, wait_start);
      if (Clock::now() - since > timeout) {
        logger()->warn("the consumer acknowledged frames up to {} of {} before the timeout",
                       last_acked_ ? std::to_string(*last_acked_) : std::string("none"),
                       *stats_.last_seq);
        break;
      }
    }
  }
  const uint64_t last_seq = stats_.last_seq.value_or(0);
  if (Status s = link_.send_end_of_stream(stats_.frames_sent, last_seq); !s) {
    logger()->error("cannot send the end of stream: {}", s.error());
    result = Status::failure("cannot send the end of stream: " + s.error());
  }
  if (Status s = link_.send_status(status_record()); !s)
    logger()->warn("cannot send the last status: {}", s.error());
  if (options_.replay) {
    const milliseconds timeout =
        stopped ? std::min(kStopFlushTimeout, options_.finish_timeout) : options_.finish_timeout;
    ScopedTimer timer(stages_, "flush");
    if (Status s = link_.flush(timeout); !s) {
      logger()->error("not every frame was acknowledged by the readers: {}", s.error());
      if (result) result = Status::failure("frames not acknowledged at the end: " + s.error());
    }
  } else {
    // Best-effort frames need no acks, but the end of stream does: a process
    // that exits at once takes it along (seen under load), and the server
    // then waits for a new stream instead of finishing.
    ScopedTimer timer(stages_, "flush");
    if (Status s = link_.flush(std::min(kStopFlushTimeout, options_.finish_timeout)); !s)
      logger()->warn("the end of stream may not have reached every reader: {}", s.error());
  }
  if (recording_ != nullptr) {
    ScopedTimer timer(stages_, "record");
    if (Status s = recording_->close(); !s) {
      logger()->error("cannot close the recording: {}", s.error());
      if (result) result = Status::failure("cannot close the recording: " + s.error());
    }
  }
  return result;
}

bool AgentRunner::sleep_until(Clock::time_point deadline) {
  for (;;) {
    if (stop_requested()) return false;
    tick();
    const auto now = Clock::now();
    if (now >= deadline) return true;
    std::this_thread::sleep_for(std::min<Clock::duration>(deadline - now, kSleepSlice));
  }
}

void AgentRunner::tick() {
  drain_acks();
  const auto now = Clock::now();
  // Only after a first ack: a consumer that never acks (a viewer, a
  // recorder) is not a dead one.
  if (!consumer_silent_ && stats_.frames_acked > 0 && stats_.last_seq && last_acked_ &&
      *stats_.last_seq > *last_acked_ && now - last_ack_progress_ > kConsumerSilence) {
    consumer_silent_ = true;
    ++stats_.consumer_silences;
    logger()->warn(
        "no frame acknowledgement from the consumer for {:.1f} s (last: frame {}, {} sent since): "
        "it stopped or died; frames go on and are counted as unacknowledged",
        seconds(now - last_ack_progress_), *last_acked_, *stats_.last_seq - *last_acked_);
  }
  if (now >= next_status_) {
    if (Status s = link_.send_status(status_record()); !s)
      logger()->debug("status not sent: {}", s.error());
    next_status_ = now + to_ms(options_.status_period_s);
    const size_t subscribers = link_.subscribers();
    if (subscribers_seen_ && subscribers != *subscribers_seen_)
      logger()->info("frame subscribers: {} -> {}", *subscribers_seen_, subscribers);
    subscribers_seen_ = subscribers;
  }
  if (now >= next_progress_) {
    const double dt = seconds(now - progress_mark_);
    const double cpu = process_cpu_seconds();
    const uint64_t bytes = stats_.color_bytes + stats_.depth_bytes;
    const uint64_t frames = stats_.frames_sent - progress_frames_mark_;
    const auto hint = producer_.size_hint();
    logger()->info("frames {}{} (bad {}), {:.1f} fps, {:.2f} MB/s, CPU {:.1f} % of one core",
                   stats_.frames_sent, hint ? "/" + std::to_string(*hint) : std::string(),
                   stats_.frames_bad, dt > 0 ? frames / dt : 0.0,
                   dt > 0 ? static_cast<double>(bytes - progress_bytes_mark_) / 1e6 / dt : 0.0,
                   dt > 0 ? 100.0 * (cpu - progress_cpu_mark_) / dt : 0.0);
    progress_mark_ = now;
    progress_cpu_mark_ = cpu;
    progress_frames_mark_ = stats_.frames_sent;
    progress_bytes_mark_ = bytes;
    next_progress_ = now + to_ms(options_.progress_period_s);
  }
}

std::string AgentRunner::summary() const {
  const AgentStats& s = stats_;
  char line[512];
  std::string out;
  const auto add = [&](const char* format, auto... args) {
    std::snprintf(line, sizeof line, format, args...);
    out += line;
  };
  add("sensor_agent: %s\n", s.stop_reason.empty() ? "stopped" : s.stop_reason.c_str());
  add("  frames: read %" PRIu64 ", sent %" PRIu64 ", bad %" PRIu64 ", dropped %" PRIu64 "\n",
      s.frames_read, s.frames_sent, s.frames_bad, s.dropped);
  for (const auto& [reason, count] : s.bad_by_reason)
    add("    bad (%s): %" PRIu64 "\n", reason.c_str(), count);
  if (s.stale_acks > 0) add("  stale acks ignored: %" PRIu64 "\n", s.stale_acks);
  add("  acknowledged by a consumer: %" PRIu64 " of %" PRIu64 " sent, unacknowledged %" PRIu64
      " (consumer silent %" PRIu64 " time(s))\n",
      s.frames_acked, s.frames_sent, s.frames_unacked(), s.consumer_silences);
  const double n = s.frames_sent > 0 ? static_cast<double>(s.frames_sent) : 1.0;
  add("  bytes per frame: colour %.1f kB, depth %.1f kB, total %.1f kB\n",
      static_cast<double>(s.color_bytes) / n / 1e3, static_cast<double>(s.depth_bytes) / n / 1e3,
      static_cast<double>(s.color_bytes + s.depth_bytes) / n / 1e3);
  add("  rate: %.2f fps, %.2f MB/s over %.2f s\n", s.fps(), s.megabytes_per_s(), s.wall_s);
  add("  CPU: %.2f ms per frame, %.1f %% of one core at %.2f fps (user %.2f s, system %.2f s; "
      "start-up %.2f s)\n",
      s.cpu_ms_per_frame(), s.cpu_percent_of_core(), s.fps(), s.cpu_user_s, s.cpu_system_s,
      s.startup_cpu_s);
  out += "  wall time per stage:\n" + stages_.summary();
  if (!out.empty() && out.back() != '\n') out += '\n';
  // One machine-readable line for scripts (tests/benchmarks/agent_cpu_benchmark.sh).
  add("agent_result frames_sent=%" PRIu64 " frames_bad=%" PRIu64
      " fps=%.3f cpu_ms_per_frame=%.3f cpu_percent=%.2f color_bytes_per_frame=%.0f "
      "depth_bytes_per_frame=%.0f mb_per_s=%.3f frames_acked=%" PRIu64 " frames_unacked=%" PRIu64
      "\n",
      s.frames_sent, s.frames_bad, s.fps(), s.cpu_ms_per_frame(), s.cpu_percent_of_core(),
      static_cast<double>(s.color_bytes) / n, static_cast<double>(s.depth_bytes) / n,
      s.megabytes_per_s(), s.frames_acked, s.frames_unacked());
  return out;
}

}  // namespace rgbd::agent
