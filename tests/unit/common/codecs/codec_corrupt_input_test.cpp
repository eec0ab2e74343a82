// Decoders on untrusted bytes: truncation, random bytes, wrong sizes and bit
// flips must fail cleanly (JPEG may also decode to an image of the right
// size), never crash or read out of bounds. Run under ASan/UBSan to prove it.
#include <cstring>
#include <random>
#include <string>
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

constexpr int kWidth = 37;  // odd, so rows do not align with anything
constexpr int kHeight = 23;

// One codec under test: depth or colour, behind one decode signature.
struct Subject {
  std::string name;
  std::vector<uint8_t> encoded;
  bool lossy;        // a damaged JPEG may still decode to some image
  cv::Mat original;  // the depth that was encoded (empty for JPEG)
  Result<cv::Mat> decode(const uint8_t* data, size_t size, int w, int h) const {
    if (!lossy) return decode_depth(data, size, depth_codec, w, h);
    return decode_color(data, size, ColorCodec::kJpeg, w, h);
  }
  DepthCodec depth_codec = DepthCodec::kPng16;
};

std::vector<Subject> subjects() {
  const cv::Mat depth = test::synthetic_depth(kWidth, kHeight, 42);
  std::vector<Subject> out;
  for (DepthCodec c : {DepthCodec::kPng16, DepthCodec::kZstd, DepthCodec::kRvl}) {
    auto e = encode_depth(depth, c);
    EXPECT_TRUE(e.ok()) << e.error();
    Subject s{to_string(c), e.ok() ? *e : std::vector<uint8_t>{}, false, depth};
    s.depth_codec = c;
    out.push_back(s);
  }
  auto jpeg = encode_color(test::synthetic_color(kWidth, kHeight), ColorCodec::kJpeg);
  EXPECT_TRUE(jpeg.ok()) << jpeg.error();
  out.push_back({"jpeg", jpeg.ok() ? *jpeg : std::vector<uint8_t>{}, true, cv::Mat()});
  return out;
}

// Depth must fail; JPEG must fail or give an image of the expected size and type.
void expect_rejected_or_sane(const Subject& s, const Result<cv::Mat>& r, const std::string& what) {
  if (!s.lossy) {
    EXPECT_FALSE(r.ok()) << s.name << ": " << what << " was accepted";
    if (!r.ok()) {
      EXPECT_FALSE(r.error().empty()) << s.name << ": " << what;
    }
    return;
  }
  if (r.ok()) {
    EXPECT_EQ(r->cols, kWidth) << what;
    EXPECT_EQ(r->rows, kHeight) << what;
    EXPECT_EQ(r->type(), CV_8UC3) << what;
  }
}

// A damaged depth stream must fail or still decode to exactly the original:
// some bits carry no information (zstd's reserved header bit, padding in its
// entropy tables), and the checksum, taken over the decoded content, rightly
// accepts those. What must never happen is a silently different image.
void expect_rejected_or_identical(const Subject& s, const Result<cv::Mat>& r,
                                  const std::string& what) {
  if (s.lossy) {
    expect_rejected_or_sane(s, r, what);
    return;
  }
  if (!r.ok()) return;
  ASSERT_EQ(r->size(), s.original.size()) << s.name << ": " << what;
  ASSERT_EQ(r->type(), CV_16UC1) << s.name << ": " << what;
  EXPECT_EQ(cv::countNonZero(*r != s.original), 0)
      << s.name << ": " << what << " decoded to a different image";
}

// Decodes a copy of exactly `size` bytes in its own allocation, so that ASan
// sees any read past the end.
Result<cv::Mat> decode_exact(const Subject& s, const std::vector<uint8_t>& bytes, size_t size,
                             int w = kWidth, int h = kHeight) {
  std::vector<uint8_t> copy(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(size));
  return s.decode(copy.empty() ? nullptr : copy.data(), copy.size(), w, h);
}

TEST(CorruptInput, IntactStreamsDecode) {
  for (const auto& s : subjects()) {
    ASSERT_FALSE(s.encoded.empty()) << s.name;
    auto r = decode_exact(s, s.encoded, s.encoded.size());
    EXPECT_TRUE(r.ok()) << s.name << ": " << r.error();
  }
}

TEST(CorruptInput, EveryTruncationFails) {
  for (const auto& s : subjects()) {
    for (size_t len = 0; len < s.encoded.size(); ++len) {
      auto r = decode_exact(s, s.encoded, len);
      // Truncation must fail for JPEG too: TurboJPEG stops at the warning.
      EXPECT_FALSE(r.ok()) << s.name << ": prefix of " << len << " of " << s.encoded.size()
                           << " bytes was accepted";
    }
  }
}

// A decoder that failed must not poison the next, intact stream (TurboJPEG's
// handle did: the good frame after a corrupt one read as 0x0).
TEST(CorruptInput, IntactStreamDecodesAfterEveryKindOfFailure) {
  for (const auto& s : subjects()) {
    std::vector<uint8_t> flipped = s.encoded;
    for (size_t i = flipped.size() / 3; i < flipped.size(); i += 5) flipped[i] ^= 0x5A;
    const std::vector<std::vector<uint8_t>> damaged = {
        std::vector<uint8_t>(s.encoded.begin(), s.encoded.begin() + s.encoded.size() / 2), flipped,
        std::vector<uint8_t>(64, 0xFF)};
    for (size_t d = 0; d < damaged.size(); ++d) {
      (void)decode_exact(s, damaged[d], damaged[d].size());
      auto r = decode_exact(s, s.encoded, s.encoded.size());
      EXPECT_TRUE(r.ok()) << s.name << " after damage " << d << ": " << r.error();
    }
  }
}

TEST(CorruptInput, NullAndEmptyBuffersFail) {
  for (const auto& s : subjects()) {
    EXPECT_FALSE(s.decode(nullptr, 0, kWidth, kHeight).ok()) << s.name;
    EXPECT_FALSE(s.decode(nullptr, 100, kWidth, kHeight).ok()) << s.name;
  }
}

TEST(CorruptInput, WrongExpectedSizeFails) {
  const std::vector<std::pair<int, int>> sizes = {
      {kWidth + 1, kHeight}, {kWidth, kHeight + 1}, {kWidth - 1, kHeight}, {kHeight, kWidth},
      {0, kHeight},          {kWidth, -1},          {1 << 20, 1 << 20},    {65535, 65535}};
  for (const auto& s : subjects()) {
    for (const auto& [w, h] : sizes) {
      auto r = decode_exact(s, s.encoded, s.encoded.size(), w, h);
      EXPECT_FALSE(r.ok()) << s.name << ": accepted as " << w << "x" << h;
    }
  }
}

TEST(CorruptInput, RandomBytesAreRejectedOrSane) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> byte(0, 255);
  std::uniform_int_distribution<size_t> length(0, 3000);
  for (const auto& s : subjects()) {
    for (int trial = 0; trial < 300; ++trial) {
      std::vector<uint8_t> bytes(length(rng));
      for (auto& b : bytes) b = static_cast<uint8_t>(byte(rng));
      expect_rejected_or_sane(s, decode_exact(s, bytes, bytes.size()), "random bytes");
    }
  }
}

TEST(CorruptInput, ValidHeaderThenRandomBytesAreRejectedOrSane) {
  // Keeps the first bytes of a valid stream (magic, size, format) so that the
  // payload parsers, not only the header checks, see garbage.
  std::mt19937 rng(8);
  std::uniform_int_distribution<int> byte(0, 255);
  std::uniform_int_distribution<size_t> length(0, 3000);
  for (const auto& s : subjects()) {
    const size_t keep = std::min<size_t>(s.encoded.size(), s.lossy ? 200 : 33);
    for (int trial = 0; trial < 300; ++trial) {
      std::vector<uint8_t> bytes(s.encoded.begin(),
                                 s.encoded.begin() + static_cast<std::ptrdiff_t>(keep));
      const size_t tail = length(rng);
      for (size_t i = 0; i < tail; ++i) bytes.push_back(static_cast<uint8_t>(byte(rng)));
      expect_rejected_or_sane(s, decode_exact(s, bytes, bytes.size()), "header + random tail");
    }
  }
}

TEST(CorruptInput, EveryBitFlipIsRejectedOrSane) {
  for (const auto& s : subjects()) {
    std::vector<uint8_t> bytes = s.encoded;
    int accepted = 0;
    for (size_t i = 0; i < bytes.size(); ++i) {
      for (int bit = 0; bit < 8; ++bit) {
        bytes[i] ^= static_cast<uint8_t>(1u << bit);
        auto r = decode_exact(s, bytes, bytes.size());
        expect_rejected_or_identical(
            s, r, "flip of bit " + std::to_string(bit) + " of byte " + std::to_string(i));
        if (r.ok()) ++accepted;
        bytes[i] ^= static_cast<uint8_t>(1u << bit);
      }
    }
    // Only a few harmless flips may pass for depth (zstd); PNG (chunk CRCs) and
    // RVL (Adler-32 over the payload) reject every one.
    if (!s.lossy && s.depth_codec != DepthCodec::kZstd) {
      EXPECT_EQ(accepted, 0) << s.name;
    }
    if (!s.lossy) {
      EXPECT_LT(accepted, 16) << s.name;
    }
    RecordProperty(s.name + "_flips_decoded", accepted);
  }
}

TEST(CorruptInput, TrailingBytesFailForDepth) {
  for (const auto& s : subjects()) {
    if (s.lossy || s.depth_codec == DepthCodec::kPng16) continue;  // PNG ignores data after IEND
    std::vector<uint8_t> bytes = s.encoded;
    bytes.push_back(0);
    EXPECT_FALSE(decode_exact(s, bytes, bytes.size()).ok()) << s.name;
  }
}

TEST(CorruptInput, Fr1FrameTruncationsFail) {
  // A real frame, truncated at a coarse grid of lengths (every prefix of a
  // full frame would take too long; the small image above covers every one).
  RGBD_REQUIRE_DATA(std::string(test::kFr1) + "/depth");
  const auto paths = test::fr1_images(::rgbd::test::data_path(std::string(test::kFr1) + "/depth"));
  ASSERT_FALSE(paths.empty());
  const cv::Mat depth = cv::imread(paths.front(), cv::IMREAD_UNCHANGED);
  for (DepthCodec c : {DepthCodec::kPng16, DepthCodec::kZstd, DepthCodec::kRvl}) {
    auto e = encode_depth(depth, c);
    ASSERT_TRUE(e.ok()) << e.error();
    Subject s{to_string(c), *e, false, depth};
    s.depth_codec = c;
    for (size_t len = 0; len < e->size(); len += 1 + e->size() / 97) {
      EXPECT_FALSE(decode_exact(s, *e, len, depth.cols, depth.rows).ok()) << s.name << " " << len;
    }
    EXPECT_FALSE(decode_exact(s, *e, e->size() - 1, depth.cols, depth.rows).ok()) << s.name;
  }
}

}  // namespace
}  // namespace rgbd::codec
