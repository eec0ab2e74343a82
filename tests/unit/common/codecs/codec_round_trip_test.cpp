// Round trips of every codec: depth exact on fr1 and edge cases, JPEG by PSNR.
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "common/codecs/codec.hpp"
#include "common/codecs/depth_codecs.hpp"
#include "tests/test_data.hpp"
#include "tests/unit/common/codecs/codec_test_util.hpp"

namespace rgbd::codec {
namespace {

const DepthCodec kDepthCodecs[] = {DepthCodec::kPng16, DepthCodec::kZstd, DepthCodec::kRvl};

bool images_equal(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return false;
  return cv::countNonZero(a != b) == 0;
}

// Encodes and decodes depth with one codec; fails the test on any difference.
void expect_exact_round_trip(const cv::Mat& depth, DepthCodec codec, const std::string& what) {
  SCOPED_TRACE(what + " with " + to_string(codec));
  auto encoded = encode_depth(depth, codec);
  ASSERT_TRUE(encoded.ok()) << encoded.error();
  auto decoded = decode_depth(encoded->data(), encoded->size(), codec, depth.cols, depth.rows);
  ASSERT_TRUE(decoded.ok()) << decoded.error();
  EXPECT_EQ(decoded->type(), CV_16UC1);
  EXPECT_TRUE(images_equal(depth, *decoded));
}

TEST(CodecTypes, NamesRoundTrip) {
  for (DepthCodec c : kDepthCodecs) {
    auto parsed = parse_depth_codec(to_string(c));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, c);
  }
  EXPECT_STREQ(to_string(DepthCodec::kPng16), "png16");
  EXPECT_STREQ(to_string(DepthCodec::kZstd), "zstd");
  EXPECT_STREQ(to_string(DepthCodec::kRvl), "rvl");
  EXPECT_STREQ(to_string(ColorCodec::kJpeg), "jpeg");
  auto jpeg = parse_color_codec("jpeg");
  ASSERT_TRUE(jpeg.ok());
  EXPECT_EQ(*jpeg, ColorCodec::kJpeg);
}

TEST(CodecTypes, UnknownNamesFail) {
  auto depth = parse_depth_codec("lz4");
  ASSERT_FALSE(depth.ok());
  EXPECT_NE(depth.error().find("lz4"), std::string::npos);
  EXPECT_FALSE(parse_depth_codec("").ok());
  EXPECT_FALSE(parse_depth_codec("PNG16").ok());
  EXPECT_FALSE(parse_color_codec("png").ok());
}

TEST(DepthRoundTrip, Fr1FramesAreExact) {
  RGBD_REQUIRE_DATA(std::string(test::kFr1) + "/depth");
  const auto paths = test::fr1_images(::rgbd::test::data_path(std::string(test::kFr1) + "/depth"));
  ASSERT_FALSE(paths.empty());
  for (const auto& path : paths) {
    const cv::Mat depth = cv::imread(path, cv::IMREAD_UNCHANGED);
    ASSERT_EQ(depth.type(), CV_16UC1) << path;
    for (DepthCodec c : kDepthCodecs) expect_exact_round_trip(depth, c, path);
  }
}

TEST(DepthRoundTrip, EdgeCasesAreExact) {
  struct Case {
    std::string name;
    cv::Mat depth;
  };
  std::vector<Case> cases = {
      {"all zeros 640x480", cv::Mat::zeros(480, 640, CV_16UC1)},
      {"all 65535 640x480", cv::Mat(480, 640, CV_16UC1, cv::Scalar(65535))},
      {"noise 640x480", test::noise_depth(640, 480, 1)},
      {"1x1 zero", cv::Mat::zeros(1, 1, CV_16UC1)},
      {"1x1 65535", cv::Mat(1, 1, CV_16UC1, cv::Scalar(65535))},
      {"1x1 one", cv::Mat(1, 1, CV_16UC1, cv::Scalar(1))},
      {"odd 7x3", test::synthetic_depth(7, 3, 2)},
      {"odd 641x479", test::synthetic_depth(641, 479, 3)},
      {"odd noise 33x17", test::noise_depth(33, 17, 4)},
      {"single row 1001x1", test::synthetic_depth(1001, 1, 5)},
      {"single column 1x999", test::synthetic_depth(1, 999, 6)},
  };
  // Alternating 0 / 65535: the largest deltas and the shortest runs.
  cv::Mat alternating(5, 9, CV_16UC1);
  for (int i = 0; i < 45; ++i) alternating.at<uint16_t>(i / 9, i % 9) = (i % 2) ? 65535 : 0;
  cases.push_back({"alternating 0/65535", alternating});
  cv::Mat jumps(4, 6, CV_16UC1);
  for (int i = 0; i < 24; ++i) jumps.at<uint16_t>(i / 6, i % 6) = (i % 2) ? 65535 : 1;
  cases.push_back({"alternating 1/65535", jumps});
  // A view into a larger image: rows are not continuous.
  const cv::Mat big = test::synthetic_depth(100, 80, 7);
  cases.push_back({"non-continuous ROI", big(cv::Rect(3, 5, 51, 37))});
  for (const auto& c : cases) {
    for (DepthCodec codec : kDepthCodecs) expect_exact_round_trip(c.depth, codec, c.name);
  }
}

TEST(DepthRoundTrip, EncodersRejectWrongInput) {
  for (DepthCodec c : kDepthCodecs) {
    SCOPED_TRACE(to_string(c));
    EXPECT_FALSE(encode_depth(cv::Mat(), c).ok());
    EXPECT_FALSE(encode_depth(cv::Mat::zeros(4, 4, CV_8UC1), c).ok());
    EXPECT_FALSE(encode_depth(cv::Mat::zeros(4, 4, CV_32FC1), c).ok());
    EXPECT_FALSE(encode_depth(cv::Mat::zeros(4, 4, CV_16UC3), c).ok());
  }
}

TEST(DepthRoundTrip, RvlIsSmallerThanRawOnFr1) {
  RGBD_REQUIRE_DATA(std::string(test::kFr1) + "/depth");
  const auto paths = test::fr1_images(::rgbd::test::data_path(std::string(test::kFr1) + "/depth"));
  ASSERT_FALSE(paths.empty());
  const cv::Mat depth = cv::imread(paths.front(), cv::IMREAD_UNCHANGED);
  for (DepthCodec c : kDepthCodecs) {
    auto encoded = encode_depth(depth, c);
    ASSERT_TRUE(encoded.ok());
    // Lossless coding of real depth should at least halve the raw size.
    EXPECT_LT(encoded->size(), depth.total() * sizeof(uint16_t) / 2) << to_string(c);
  }
}

double psnr(const cv::Mat& a, const cv::Mat& b) {
  return cv::PSNR(a, b);
}

TEST(ColorRoundTrip, JpegQuality90OnFr1IsAbove35dB) {
  RGBD_REQUIRE_DATA(std::string(test::kFr1) + "/rgb");
  const auto paths = test::fr1_images(::rgbd::test::data_path(std::string(test::kFr1) + "/rgb"));
  ASSERT_FALSE(paths.empty());
  double worst = 1e9;
  for (size_t i = 0; i < paths.size(); i += 5) {
    const cv::Mat bgr = cv::imread(paths[i], cv::IMREAD_COLOR);
    ASSERT_EQ(bgr.type(), CV_8UC3) << paths[i];
    auto encoded = encode_color(bgr, ColorCodec::kJpeg, 90);
    ASSERT_TRUE(encoded.ok()) << encoded.error();
    auto decoded =
        decode_color(encoded->data(), encoded->size(), ColorCodec::kJpeg, bgr.cols, bgr.rows);
    ASSERT_TRUE(decoded.ok()) << decoded.error();
    ASSERT_EQ(decoded->type(), CV_8UC3);
    ASSERT_EQ(decoded->size(), bgr.size());
    const double db = psnr(bgr, *decoded);
    EXPECT_GE(db, 35.0) << paths[i];
    worst = std::min(worst, db);
  }
  RecordProperty("worst_psnr_db", std::to_string(worst));
}

TEST(ColorRoundTrip, JpegSmallAndOddSizes) {
  for (cv::Size size : {cv::Size(1, 1), cv::Size(7, 3), cv::Size(33, 17), cv::Size(641, 479)}) {
    const cv::Mat bgr = test::synthetic_color(size.width, size.height);
    auto encoded = encode_color(bgr, ColorCodec::kJpeg);
    ASSERT_TRUE(encoded.ok()) << encoded.error();
    auto decoded =
        decode_color(encoded->data(), encoded->size(), ColorCodec::kJpeg, size.width, size.height);
    ASSERT_TRUE(decoded.ok()) << decoded.error();
    EXPECT_EQ(decoded->size(), size);
  }
  // Non-continuous input (a view into a larger image).
  const cv::Mat big = test::synthetic_color(64, 48);
  const cv::Mat roi = big(cv::Rect(5, 3, 31, 29));
  auto encoded = encode_color(roi, ColorCodec::kJpeg);
  ASSERT_TRUE(encoded.ok()) << encoded.error();
  auto decoded = decode_color(encoded->data(), encoded->size(), ColorCodec::kJpeg, 31, 29);
  ASSERT_TRUE(decoded.ok()) << decoded.error();
  EXPECT_GE(psnr(roi.clone(), *decoded), 30.0);
}

TEST(ColorRoundTrip, JpegRejectsWrongInput) {
  const cv::Mat bgr = test::synthetic_color(16, 16);
  EXPECT_FALSE(encode_color(cv::Mat(), ColorCodec::kJpeg).ok());
  EXPECT_FALSE(encode_color(cv::Mat::zeros(8, 8, CV_8UC1), ColorCodec::kJpeg).ok());
  EXPECT_FALSE(encode_color(cv::Mat::zeros(8, 8, CV_16UC3), ColorCodec::kJpeg).ok());
  EXPECT_FALSE(encode_color(bgr, ColorCodec::kJpeg, 0).ok());
  EXPECT_FALSE(encode_color(bgr, ColorCodec::kJpeg, 101).ok());
  EXPECT_TRUE(encode_color(bgr, ColorCodec::kJpeg, 1).ok());
  EXPECT_TRUE(encode_color(bgr, ColorCodec::kJpeg, 100).ok());
}

TEST(Codecs, ConcurrentUseIsSafe) {
  const cv::Mat depth = test::synthetic_depth(160, 120, 11);
  const cv::Mat bgr = test::synthetic_color(160, 120);
  std::vector<std::thread> threads;
  std::vector<int> failures(4, 0);
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      for (int i = 0; i < 50; ++i) {
        for (DepthCodec c : kDepthCodecs) {
          auto e = encode_depth(depth, c);
          if (!e) {
            ++failures[t];
            continue;
          }
          auto d = decode_depth(e->data(), e->size(), c, depth.cols, depth.rows);
          if (!d || !images_equal(depth, *d)) ++failures[t];
        }
        auto e = encode_color(bgr, ColorCodec::kJpeg);
        if (!e) {
          ++failures[t];
          continue;
        }
        auto d = decode_color(e->data(), e->size(), ColorCodec::kJpeg, bgr.cols, bgr.rows);
        if (!d || d->size() != bgr.size()) ++failures[t];
      }
    });
  }
  for (auto& th : threads) th.join();
  for (int t = 0; t < 4; ++t) EXPECT_EQ(failures[t], 0) << "thread " << t;
}

}  // namespace
}  // namespace rgbd::codec
