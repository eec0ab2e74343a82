#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>

namespace rgbd {

// Wall-clock time in nanoseconds since the Unix epoch: the stamps of status
// messages and recordings, comparable between processes and hosts.
inline int64_t unix_time_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// Accumulates wall time per named stage; thread-safe, cheap enough per frame.
class StageTimings {
 public:
  struct Stats {
    long count = 0;
    double total_ms = 0.0;
    double max_ms = 0.0;
    double mean_ms() const { return count ? total_ms / count : 0.0; }
  };

  void add(const std::string& stage, double ms);
  std::map<std::string, Stats> snapshot() const;
  // A table: stage, calls, mean ms, max ms, total ms.
  std::string summary() const;

 private:
  mutable std::mutex mutex_;
  std::map<std::string, Stats> stats_;  // guarded by mutex_
};

// Adds the time between construction and destruction to one stage.
class ScopedTimer {
 public:
  ScopedTimer(StageTimings& timings, std::string stage)
      : timings_(timings), stage_(std::move(stage)), start_(std::chrono::steady_clock::now()) {}
  ~ScopedTimer() {
    const auto end = std::chrono::steady_clock::now();
    timings_.add(stage_, std::chrono::duration<double, std::milli>(end - start_).count());
  }
  ScopedTimer(const ScopedTimer&) = delete;
  ScopedTimer& operator=(const ScopedTimer&) = delete;

 private:
  StageTimings& timings_;
  std::string stage_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace rgbd
