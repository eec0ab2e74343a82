// libFuzzer target for the JPEG colour decoder (TurboJPEG behind
// codec::decode_jpeg).
//
// Input: [width - 1] [height - 1] [jpeg stream...]; the expected size is what
// the caller takes from the frame's intrinsics (1..256 here).
//
// Properties: the decoder never crashes and returns either a failure or a
// CV_8UC3 image of exactly the expected size; and after any failure the
// same thread still decodes a good stream (the decompressor is replaced
// after an error, see TurboJpeg::reset_decompressor).

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "common/codecs/jpeg_codec.hpp"
#include "tests/fuzz/fuzz_util.hpp"

namespace {

constexpr int kGoodWidth = 24;
constexpr int kGoodHeight = 16;

const std::vector<uint8_t>& good_stream() {
  static const std::vector<uint8_t> stream = [] {
    cv::Mat bgr(kGoodHeight, kGoodWidth, CV_8UC3);
    cv::randu(bgr, cv::Scalar::all(0), cv::Scalar::all(255));
    auto encoded = rgbd::codec::encode_jpeg(bgr, 90);
    RGBD_FUZZ_CHECK(encoded.ok(), encoded.error());
    return *encoded;
  }();
  return stream;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  good_stream();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 2) return 0;
  const int width = data[0] + 1;
  const int height = data[1] + 1;
  const std::vector<uint8_t> stream(data + 2, data + size);  // exact size for ASan

  auto decoded = rgbd::codec::decode_jpeg(stream.data(), stream.size(), width, height);
  if (decoded) {
    RGBD_FUZZ_CHECK(decoded->type() == CV_8UC3 && decoded->cols == width && decoded->rows == height,
                    std::to_string(decoded->cols) + "x" + std::to_string(decoded->rows));
    return 0;
  }
  RGBD_FUZZ_CHECK(!decoded.error().empty(), "a failure without a reason");
  const std::vector<uint8_t>& good = good_stream();
  auto after = rgbd::codec::decode_jpeg(good.data(), good.size(), kGoodWidth, kGoodHeight);
  RGBD_FUZZ_CHECK(after.ok(), "good stream after a failure: " + after.error());
  return 0;
}
