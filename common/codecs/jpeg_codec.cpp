#include "common/codecs/jpeg_codec.hpp"

#include <string>

#include <turbojpeg.h>

#include "common/codecs/byte_io.hpp"

namespace rgbd::codec {

namespace {

// Full-resolution chroma: fr1 colour at quality 90 loses 2-3 dB PSNR with
// 4:2:0 (about 32-34 dB), which is below what the server's matching expects.
constexpr int kSubsampling = TJSAMP_444;
// Stop at the first warning (a truncated or damaged stream) rather than hand
// back a partly grey image, and bound the work a crafted progressive stream
// can cause.
constexpr int kDecodeFlags = TJFLAG_STOPONWARNING | TJFLAG_LIMITSCANS;

std::string tj_error(tjhandle handle) {
  return tjGetErrorStr2(handle);
}

}  // namespace

TurboJpeg::TurboJpeg() : compressor_(tjInitCompress()), decompressor_(tjInitDecompress()) {}

TurboJpeg::~TurboJpeg() {
  if (compressor_ != nullptr) tjDestroy(compressor_);
  if (decompressor_ != nullptr) tjDestroy(decompressor_);
  if (buffer_ != nullptr) tjFree(buffer_);
}

Result<std::vector<uint8_t>> TurboJpeg::encode(const cv::Mat& bgr, int quality) {
  using R = Result<std::vector<uint8_t>>;
  if (compressor_ == nullptr) return R::failure("jpeg: could not create a TurboJPEG compressor");
  if (bgr.empty() || bgr.type() != CV_8UC3) {
    return R::failure("jpeg: colour must be a non-empty CV_8UC3 BGR image");
  }
  if (Status s = detail::check_expected_size(bgr.cols, bgr.rows); !s) return R::failure(s.error());
  if (quality < 1 || quality > 100) {
    return R::failure("jpeg: quality " + std::to_string(quality) + " outside 1..100");
  }
  // A buffer of tjBufSize never needs to grow, so TurboJPEG never reallocates it.
  const unsigned long needed = tjBufSize(bgr.cols, bgr.rows, kSubsampling);
  if (needed == static_cast<unsigned long>(-1)) return R::failure("jpeg: " + tj_error(nullptr));
  if (needed > buffer_size_) {
    if (buffer_ != nullptr) tjFree(buffer_);
    buffer_ = tjAlloc(static_cast<int>(needed));
    buffer_size_ = buffer_ != nullptr ? needed : 0;
    if (buffer_ == nullptr) return R::failure("jpeg: out of memory");
  }
  unsigned long jpeg_size = buffer_size_;
  if (tjCompress2(compressor_, bgr.data, bgr.cols, static_cast<int>(bgr.step[0]), bgr.rows,
                  TJPF_BGR, &buffer_, &jpeg_size, kSubsampling, quality, TJFLAG_NOREALLOC) != 0) {
    return R::failure("jpeg: encoding failed: " + tj_error(compressor_));
  }
  return std::vector<uint8_t>(buffer_, buffer_ + jpeg_size);
}

std::string TurboJpeg::reset_decompressor() {
  // libjpeg-turbo 2.1 leaves a handle that failed mid-stream unusable: the
  // next good stream then reads as a 0x0 image. A fresh handle costs ~10 us.
  std::string error = tj_error(decompressor_);
  tjDestroy(decompressor_);
  decompressor_ = tjInitDecompress();
  return error;
}

Result<cv::Mat> TurboJpeg::decode(const uint8_t* data, size_t size, int width, int height) {
  using R = Result<cv::Mat>;
  if (decompressor_ == nullptr)
    return R::failure("jpeg: could not create a TurboJPEG decompressor");
  if (Status s = detail::check_expected_size(width, height); !s) return R::failure(s.error());
  if (data == nullptr || size == 0) return R::failure("jpeg: empty buffer");
  int w = 0;
  int h = 0;
  int subsampling = 0;
  int colourspace = 0;
  if (tjDecompressHeader3(decompressor_, data, static_cast<unsigned long>(size), &w, &h,
                          &subsampling, &colourspace) != 0) {
    return R::failure("jpeg: bad header: " + reset_decompressor());
  }
  if (w != width || h != height) {
    return R::failure("jpeg: image is " + std::to_string(w) + "x" + std::to_string(h) +
                      ", expected " + std::to_string(width) + "x" + std::to_string(height));
  }
  cv::Mat bgr(height, width, CV_8UC3);
  if (tjDecompress2(decompressor_, data, static_cast<unsigned long>(size), bgr.data, width,
                    static_cast<int>(bgr.step[0]), height, TJPF_BGR, kDecodeFlags) != 0) {
    return R::failure("jpeg: decoding failed: " + reset_decompressor());
  }
  return bgr;
}

namespace {
TurboJpeg& thread_turbo_jpeg() {
  thread_local TurboJpeg instance;
  return instance;
}
}  // namespace

Result<std::vector<uint8_t>> encode_jpeg(const cv::Mat& bgr, int quality) {
  return thread_turbo_jpeg().encode(bgr, quality);
}

Result<cv::Mat> decode_jpeg(const uint8_t* data, size_t size, int width, int height) {
  return thread_turbo_jpeg().decode(data, size, width, height);
}

}  // namespace rgbd::codec
