// Test helper of dds_test: one end of the two-process exchange.
//   dds_echo pub XML DOMAIN FRAMES           publishes FRAMES frames reliably
//   dds_echo sub XML DOMAIN FRAMES OUT_FILE  receives them, writes
//       "<count> <checksum hex> <MB/s> <median latency ms>" to OUT_FILE
// The publisher stamps each frame with CLOCK_MONOTONIC, shared by the two
// processes on one host, so the subscriber can measure latency.

#include <algorithm>
#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "common/dds/participant.hpp"
#include "common/dds/publisher.hpp"
#include "common/dds/subscriber.hpp"
#include "common/dds/topics.hpp"
#include "tests/unit/common/dds/dds_test_support.hpp"

namespace {

using namespace std::chrono_literals;
using rgbd::dds::Participant;
using rgbd::dds::TopicQos;
namespace t = rgbd::dds::testing;

int run_pub(Participant& participant, uint64_t frames) {
  // A writer history as deep as the reader's (16) made Fast DDS 2.9 block
  // write() for the whole max_blocking time now and then under load; the
  // agent's writer is deeper than the server's reader for the same reason.
  auto pub = rgbd::dds::Publisher<rgbd_msg::RgbdFramePubSubType>::create(
      participant, rgbd::dds::kTopicFrames, TopicQos::replay(32));
  if (!pub) return std::fprintf(stderr, "dds_echo pub: %s\n", pub.error().c_str()), 2;
  if (!(*pub)->wait_for_matched(1, 30s)) return std::fprintf(stderr, "dds_echo pub: no match\n"), 3;
  for (uint64_t i = 0; i < frames; ++i) {
    rgbd_msg::RgbdFrame f = t::make_frame(i);
    f.stamp_ns(t::monotonic_ns());  // not part of the checksum
    if (auto s = (*pub)->publish(f); !s) {
      return std::fprintf(stderr, "dds_echo pub: %s\n", s.error().c_str()), 4;
    }
  }
  if (auto s = (*pub)->wait_for_acknowledgments(30s); !s) {
    return std::fprintf(stderr, "dds_echo pub: %s\n", s.error().c_str()), 5;
  }
  return 0;
}

int run_sub(Participant& participant, uint64_t frames, const std::string& out_file) {
  auto sub = rgbd::dds::Subscriber<rgbd_msg::RgbdFramePubSubType>::create(
      participant, rgbd::dds::kTopicFrames, TopicQos::replay(16), 8);
  if (!sub) return std::fprintf(stderr, "dds_echo sub: %s\n", sub.error().c_str()), 2;
  uint64_t checksum = t::kFnvBasis;
  uint64_t count = 0;
  double bytes = 0;
  std::vector<double> latency_ms;
  int64_t first_ns = 0;
  int64_t last_ns = 0;
  while (count < frames) {
    auto f = (*sub)->take(30s);
    if (!f) break;
    last_ns = t::monotonic_ns();
    if (count == 0) first_ns = last_ns;
    latency_ms.push_back(static_cast<double>(last_ns - f->stamp_ns()) * 1e-6);
    bytes += static_cast<double>(f->color().size() + f->depth().size());
    checksum = t::frame_checksum(checksum, *f);
    ++count;
  }
  std::sort(latency_ms.begin(), latency_ms.end());
  const double seconds = static_cast<double>(last_ns - first_ns) * 1e-9;
  // The first frame opens the clock, so its bytes do not count.
  const double mbps =
      count > 1 && seconds > 0
          ? (bytes * static_cast<double>(count - 1) / static_cast<double>(count)) / seconds / 1e6
          : 0.0;
  const double median = latency_ms.empty() ? 0.0 : latency_ms[latency_ms.size() / 2];
  FILE* out = std::fopen(out_file.c_str(), "w");
  if (out == nullptr) return 6;
  std::fprintf(out, "%" PRIu64 " %016" PRIx64 " %.1f %.2f\n", count, checksum, mbps, median);
  std::fclose(out);
  return count == frames ? 0 : 7;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 5) {
    std::fprintf(stderr, "usage: dds_echo pub|sub XML DOMAIN FRAMES [OUT_FILE]\n");
    return 1;
  }
  const std::string role = argv[1];
  auto participant = Participant::create(argv[2], rgbd::dds::kProfileOneHost,
                                         static_cast<uint32_t>(std::atoi(argv[3])));
  if (!participant) return std::fprintf(stderr, "dds_echo: %s\n", participant.error().c_str()), 2;
  const uint64_t frames = std::strtoull(argv[4], nullptr, 10);
  if (role == "pub") return run_pub(**participant, frames);
  if (role == "sub" && argc >= 6) return run_sub(**participant, frames, argv[5]);
  return 1;
}
