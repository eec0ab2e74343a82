#pragma once

// What the multi-process benchmarks measure about their children and their
// figures, in one place so that every benchmark reports them the same way.

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "tests/process_util.hpp"

namespace rgbd::bench {

// The value at rank p (0..1) of the sorted samples (p = 1: the maximum).
inline double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size())));
  return v[i];
}

// The middle value; the mean of the two middle ones for an even count.
inline double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// CPU seconds (user + system) a running process has used so far.
inline double cpu_seconds(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  std::getline(in, line);
  const size_t close = line.rfind(')');
  if (close == std::string::npos) return 0.0;
  std::istringstream rest(line.substr(close + 2));
  std::string field;
  double utime = 0, stime = 0;
  for (int i = 3; i <= 15 && rest >> field; ++i) {
    if (i == 14) utime = std::stod(field);
    if (i == 15) stime = std::stod(field);
  }
  return (utime + stime) / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

// Resident memory (VmRSS) in kB; 0 once the process is gone.
inline uint64_t rss_kb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stoull(line.substr(6));
  }
  return 0;
}

// The 1-minute load average: the machine is shared, so figures carry it.
inline double load_average() {
  double load[1] = {0.0};
  return ::getloadavg(load, 1) == 1 ? load[0] : -1.0;
}

// The number after "key=" in a process's output (the agent's `agent_result`
// line), -1 when absent.
inline double value_after(const std::string& output, const std::string& key) {
  std::smatch m;
  if (std::regex_search(output, m, std::regex(key + "=([0-9.]+)"))) return std::stod(m[1]);
  return -1.0;
}

// Records a TUM folder once through the agent (encoded as it sends it), so
// that every later run replays the same bytes and the agent costs ~1 ms per
// frame (no PNG decoding) on the shared cores. Live QoS with nobody
// listening: nothing waits for a reader. Empty on success, else the log.
inline std::string record_dataset(const std::string& bin_dir, const std::string& dds_xml,
                                  const std::string& dataset, const std::string& recording,
                                  uint32_t domain, const std::string& log_file) {
  rgbd::test::ChildProcess agent(
      {bin_dir + "/sensor_agent", "--source", "tum:" + dataset, "--pace", "max", "--qos", "live",
       "--record", recording, "--domain", std::to_string(domain), "--dds-xml", dds_xml},
      log_file);
  if (agent.wait(std::chrono::minutes(10)) != 0) return agent.output() + "\n(recording failed)";
  return {};
}

}  // namespace rgbd::bench
