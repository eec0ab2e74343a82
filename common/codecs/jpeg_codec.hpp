#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "common/result.hpp"

namespace rgbd::codec {

constexpr int kDefaultJpegQuality = 90;

// TurboJPEG compressor and decompressor handles plus an output buffer, made
// once and reused for every frame (creating them per frame costs more than
// a small image). Not thread-safe: use one object per thread, as the free
// functions below do.
class TurboJpeg {
 public:
  TurboJpeg();
  ~TurboJpeg();
  TurboJpeg(const TurboJpeg&) = delete;
  TurboJpeg& operator=(const TurboJpeg&) = delete;

  // Encodes a BGR CV_8UC3 image, quality 1..100, 4:4:4 chroma. Owner thread only.
  Result<std::vector<uint8_t>> encode(const cv::Mat& bgr, int quality);
  // Decodes to BGR CV_8UC3; fails unless the stream is width x height and decodes
  // without error or warning. Owner thread only.
  Result<cv::Mat> decode(const uint8_t* data, size_t size, int width, int height);

 private:
  // Replaces the decompressor after a failure; returns the failure's message.
  std::string reset_decompressor();

  void* compressor_ = nullptr;       // tjhandle, kept opaque so turbojpeg.h stays private
  void* decompressor_ = nullptr;     // tjhandle
  unsigned char* buffer_ = nullptr;  // tjAlloc'ed, reused between frames
  unsigned long buffer_size_ = 0;
};

// Encodes with this thread's TurboJpeg object. Any thread.
Result<std::vector<uint8_t>> encode_jpeg(const cv::Mat& bgr, int quality = kDefaultJpegQuality);
// Decodes with this thread's TurboJpeg object. Any thread.
Result<cv::Mat> decode_jpeg(const uint8_t* data, size_t size, int width, int height);

}  // namespace rgbd::codec
