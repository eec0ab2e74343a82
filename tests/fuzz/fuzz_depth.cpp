// libFuzzer target for one lossless depth decoder (fuzz_depth_png16,
// fuzz_depth_zstd, fuzz_depth_rvl: RGBD_FUZZ_DEPTH_CODEC picks it).
//
// Input: [width - 1] [height - 1] [flags] [stream...]. The expected size is
// what the caller takes from the frame's intrinsics (1..256 here, so that a
// header claiming a large image costs little). flags bit 0: recompute the
// stream's checksums first (RVL's Adler-32, PNG's chunk CRCs), so that
// mutations reach the parser behind the checksum; without it they test the
// checksum check itself.
//
// Properties: the decoder never crashes, reads only its input, and returns
// either a failure or a CV_16UC1 image of exactly the expected size that the
// same codec encodes and decodes again to the identical image.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "common/codecs/codec.hpp"
#include "tests/fuzz/fuzz_util.hpp"

namespace {

using rgbd::codec::DepthCodec;

constexpr DepthCodec kCodec = DepthCodec::RGBD_FUZZ_DEPTH_CODEC;

// PNG: every chunk that fits gets the CRC of its type and data.
void fix_png_crcs(std::vector<uint8_t>& s) {
  size_t at = 8;  // after the signature
  while (at + 12 <= s.size()) {
    const uint32_t length = rgbd::fuzz::get_u32_be(&s[at]);
    if (length > s.size() - at - 12) break;
    const uint32_t crc = rgbd::fuzz::crc32(&s[at + 4], 4 + size_t{length});
    rgbd::fuzz::put_u32_be(&s[at + 8 + length], crc);
    at += 12 + size_t{length};
  }
}

// RVL: header (12 bytes), Adler-32 of the payload, payload.
void fix_rvl_checksum(std::vector<uint8_t>& s) {
  if (s.size() < 16) return;
  rgbd::fuzz::put_u32_le(&s[12], rgbd::fuzz::adler32(s.data() + 16, s.size() - 16));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 3) return 0;
  const int width = data[0] + 1;
  const int height = data[1] + 1;
  const bool fix_checksums = (data[2] & 1u) != 0;
  // An exact-size copy: ASan reports a read past the stream's end.
  std::vector<uint8_t> stream(data + 3, data + size);
  if (fix_checksums) {
    if (kCodec == DepthCodec::kPng16) fix_png_crcs(stream);
    if (kCodec == DepthCodec::kRvl) fix_rvl_checksum(stream);
  }

  auto decoded = rgbd::codec::decode_depth(stream.data(), stream.size(), kCodec, width, height);
  if (!decoded) {
    RGBD_FUZZ_CHECK(!decoded.error().empty(), "a failure without a reason");
    return 0;
  }
  const cv::Mat& depth = *decoded;
  RGBD_FUZZ_CHECK(depth.type() == CV_16UC1 && depth.cols == width && depth.rows == height,
                  std::to_string(depth.cols) + "x" + std::to_string(depth.rows));

  auto encoded = rgbd::codec::encode_depth(depth, kCodec);
  RGBD_FUZZ_CHECK(encoded.ok(), encoded.error());
  auto again = rgbd::codec::decode_depth(encoded->data(), encoded->size(), kCodec, width, height);
  RGBD_FUZZ_CHECK(again.ok(), again.error());
  RGBD_FUZZ_CHECK(cv::countNonZero(*again != depth) == 0, "round trip changed the image");
  return 0;
}
