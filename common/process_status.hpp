#pragma once

#include <cstdint>
#include <map>
#include <string>

namespace rgbd {

// The counters a process reports on its status topic (plain data; the DDS
// layer converts it). Rejections are counted per reason, so a user sees
// *why* frames or requests were refused, not only how many.
struct ProcessStatusRecord {
  std::string process;
  int64_t stamp_ns = 0;
  uint64_t frames_in = 0;
  uint64_t frames_out = 0;
  uint64_t dropped = 0;
  std::map<std::string, uint64_t> rejected;
  // Notable events by name (a frame source lost, a new stream), counted.
  std::map<std::string, uint64_t> events;

  uint64_t rejected_total() const {
    uint64_t n = 0;
    for (const auto& [reason, count] : rejected) n += count;
    return n;
  }
};

}  // namespace rgbd
