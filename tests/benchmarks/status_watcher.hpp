#pragma once

// Reads the processes' status topics (agent/status, slam/status, map/status)
// so that a benchmark learns how many frames and keyframes went through, with
// the publisher's own stamps: rates then need no log parsing and do not
// depend on when this process happened to look.

#include <atomic>
#include <chrono>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "common/dds/frame_messages.hpp"
#include "common/dds/participant.hpp"
#include "common/dds/subscriber.hpp"
#include "common/dds/topics.hpp"
#include "common/process_status.hpp"
#include "rgbd_msg/rgbd_statusPubSubTypes.h"

namespace rgbd::bench {

class StatusWatcher {
 public:
  using StatusSub = dds::Subscriber<rgbd_msg::ProcessStatusPubSubType>;

  static std::unique_ptr<StatusWatcher> create(const std::string& dds_xml, uint32_t domain,
                                               std::string* error) {
    std::unique_ptr<StatusWatcher> w(new StatusWatcher());
    auto participant = dds::Participant::create(dds_xml, "rgbd_one_host", domain);
    if (!participant) {
      *error = participant.error();
      return nullptr;
    }
    w->participant_ = std::move(participant.value());
    for (const char* topic :
         {dds::kTopicAgentStatus, dds::kTopicSlamStatus, dds::kTopicMapStatus}) {
      auto sub = StatusSub::create(*w->participant_, topic, dds::TopicQos::status(), 64);
      if (!sub) {
        *error = sub.error();
        return nullptr;
      }
      w->subs_.push_back(std::move(sub.value()));
    }
    StatusWatcher* self = w.get();
    w->thread_ = std::thread([self] { self->run(); });
    return w;
  }
  ~StatusWatcher() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  StatusWatcher(const StatusWatcher&) = delete;
  StatusWatcher& operator=(const StatusWatcher&) = delete;

  std::optional<ProcessStatusRecord> latest(const std::string& process) const {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = history_.find(process);
    if (it == history_.end() || it->second.empty()) return std::nullopt;
    return it->second.back();
  }
  std::vector<ProcessStatusRecord> history(const std::string& process) const {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = history_.find(process);
    return it == history_.end() ? std::vector<ProcessStatusRecord>{} : it->second;
  }

  // frames_out per second between the first status stamped at or after t0_ns
  // and the last one stamped at or before t1_ns (the publisher's clock);
  // 0 with fewer than two such samples.
  double frames_out_rate(const std::string& process, int64_t t0_ns, int64_t t1_ns,
                         uint64_t* frames = nullptr) const {
    const auto h = history(process);
    const ProcessStatusRecord* first = nullptr;
    const ProcessStatusRecord* last = nullptr;
    for (const auto& s : h) {
      if (s.stamp_ns < t0_ns || s.stamp_ns > t1_ns) continue;
      if (!first) first = &s;
      last = &s;
    }
    if (!first || last == first) return 0.0;
    if (frames) *frames = last->frames_out - first->frames_out;
    return static_cast<double>(last->frames_out - first->frames_out) /
           (static_cast<double>(last->stamp_ns - first->stamp_ns) * 1e-9);
  }

 private:
  StatusWatcher() = default;
  void run() {
    using namespace std::chrono_literals;
    while (!stop_) {
      bool got = false;
      for (auto& sub : subs_) {
        while (auto msg = sub->take(0ms)) {
          ProcessStatusRecord r = dds::from_msg(*msg);
          std::lock_guard<std::mutex> lock(mutex_);
          history_[r.process].push_back(std::move(r));
          got = true;
        }
      }
      if (!got) std::this_thread::sleep_for(50ms);
    }
  }

  std::unique_ptr<dds::Participant> participant_;
  std::vector<std::unique_ptr<StatusSub>> subs_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  mutable std::mutex mutex_;
  std::map<std::string, std::vector<ProcessStatusRecord>> history_;  // guarded by mutex_
};

}  // namespace rgbd::bench
