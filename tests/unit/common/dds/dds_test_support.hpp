#pragma once

// Shared by the DDS tests and their helper executable: deterministic frames,
// a checksum, and a private domain id per test.

#include <unistd.h>
#include <chrono>
#include <cstdint>
#include <cstring>
#include <functional>
#include <string>

#include "rgbd_msg/rgbd_framePubSubTypes.h"

namespace rgbd::dds::testing {

// Roughly 1.5 MB: a 640x480 JPEG-sized colour blob and a lossless depth blob.
inline constexpr size_t kColorBytes = 900 * 1024;
inline constexpr size_t kDepthBytes = 600 * 1024;

inline void fill_bytes(std::vector<uint8_t>& bytes, size_t n, uint64_t seed) {
  bytes.resize(n);
  uint64_t x = seed * 0x9E3779B97F4A7C15ull + 1;
  for (size_t i = 0; i < n; i += 8) {
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    std::memcpy(bytes.data() + i, &x, n - i < 8 ? n - i : 8);
  }
}

// Frame `seq` with content that depends on seq only, so a receiver can
// rebuild what it should have got.
inline rgbd_msg::RgbdFrame make_frame(uint64_t seq, size_t color_bytes = kColorBytes,
                                      size_t depth_bytes = kDepthBytes) {
  rgbd_msg::RgbdFrame f;
  f.seq(seq);
  f.stamp_ns(static_cast<int64_t>(seq) * 33333333);
  f.depth_stamp_ns(f.stamp_ns() + 1000);
  f.camera_id("test_cam");
  f.intrinsics().width(640);
  f.intrinsics().height(480);
  f.intrinsics().fx(525.0);
  f.intrinsics().fy(525.0);
  f.intrinsics().cx(319.5);
  f.intrinsics().cy(239.5);
  f.intrinsics().depth_units_per_metre(5000.0);
  f.color_codec(rgbd_msg::COLOR_CODEC_JPEG);
  f.depth_codec(rgbd_msg::DEPTH_CODEC_RVL_ZSTD);
  fill_bytes(f.color(), color_bytes, 2 * seq + 1);
  fill_bytes(f.depth(), depth_bytes, 2 * seq + 2);
  f.sharpness(static_cast<float>(seq));
  return f;
}

// FNV-1a over the identifying fields and the payload bytes.
inline uint64_t fnv1a(uint64_t h, const void* data, size_t n) {
  const auto* p = static_cast<const uint8_t*>(data);
  for (size_t i = 0; i < n; ++i) {
    h ^= p[i];
    h *= 0x100000001B3ull;
  }
  return h;
}
inline constexpr uint64_t kFnvBasis = 0xCBF29CE484222325ull;

inline uint64_t frame_checksum(uint64_t h, const rgbd_msg::RgbdFrame& f) {
  const uint64_t seq = f.seq();
  h = fnv1a(h, &seq, sizeof seq);
  h = fnv1a(h, f.color().data(), f.color().size());
  return fnv1a(h, f.depth().data(), f.depth().size());
}

// A domain id in 1..200 from a name and this process id, so that tests run
// in parallel (ctest -j) do not see each other.
inline uint32_t private_domain(const std::string& name) {
  const size_t h = std::hash<std::string>{}(name) ^ (static_cast<size_t>(::getpid()) * 2654435761u);
  return static_cast<uint32_t>(h % 200) + 1;
}

inline int64_t monotonic_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace rgbd::dds::testing
