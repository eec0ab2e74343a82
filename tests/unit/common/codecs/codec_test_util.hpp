#pragma once

// Shared inputs of the codec tests: fr1 frames and small synthetic images.

#include <algorithm>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

namespace rgbd::codec::test {

inline constexpr char kFr1[] = "rgbd_dataset_freiburg1_xyz";

// Sorted image paths in a folder of the fr1 window ("depth" or "rgb").
inline std::vector<std::string> fr1_images(const std::string& folder_path) {
  std::vector<std::string> paths;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(folder_path, ec)) {
    if (entry.path().extension() == ".png") paths.push_back(entry.path().string());
  }
  std::sort(paths.begin(), paths.end());
  return paths;
}

// A depth-like image: smooth ramps with zero holes and some noise.
inline cv::Mat synthetic_depth(int width, int height, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> noise(-3, 3);
  std::uniform_int_distribution<int> hole(0, 9);
  cv::Mat depth(height, width, CV_16UC1);
  for (int r = 0; r < height; ++r) {
    for (int c = 0; c < width; ++c) {
      const int v = 5000 + 40 * r + 15 * c + noise(rng);
      depth.at<uint16_t>(r, c) = hole(rng) == 0 ? 0 : static_cast<uint16_t>(v);
    }
  }
  return depth;
}

// Uniform noise over the whole uint16 range (the worst case for every codec).
inline cv::Mat noise_depth(int width, int height, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> value(0, 65535);
  cv::Mat depth(height, width, CV_16UC1);
  for (int r = 0; r < height; ++r) {
    for (int c = 0; c < width; ++c) depth.at<uint16_t>(r, c) = static_cast<uint16_t>(value(rng));
  }
  return depth;
}

// A small colour image with structure (gradients and a rectangle).
inline cv::Mat synthetic_color(int width, int height) {
  cv::Mat bgr(height, width, CV_8UC3);
  for (int r = 0; r < height; ++r) {
    for (int c = 0; c < width; ++c) {
      bgr.at<cv::Vec3b>(r, c) = cv::Vec3b(static_cast<uint8_t>(8 * c), static_cast<uint8_t>(8 * r),
                                          static_cast<uint8_t>((r > 8 && c > 8) ? 200 : 30));
    }
  }
  return bgr;
}

}  // namespace rgbd::codec::test
