// Place recognition for loop closure: the online vocabulary of binary words,
// bags of words, and the keyframe database, on ORB descriptors of rendered
// frames of the walking robot's lap (messor_tripod95, without blur).
#include "slam_server/core/place_recognition.hpp"

#include <vector>

#include <gtest/gtest.h>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "common/sim/synthetic_source.hpp"

namespace rgbd::slam {
namespace {

// ORB descriptors of frames `indices` of the lap (0.152 m/s: 30 frames are
// 15 cm apart; frame 500, half a lap on, looks at the other side of the room).
std::vector<cv::Mat> lap_descriptors(const std::vector<size_t>& indices) {
  SyntheticSource::Options options;
  options.scene = "messor_tripod95";
  options.seed = 7;
  options.gait_blur = 0.0;
  options.frames = 600;
  auto source = SyntheticSource::open(options);
  EXPECT_TRUE(source.ok()) << source.error();
  std::vector<cv::Mat> out;
  if (!source.ok()) return out;
  cv::Ptr<cv::ORB> orb = cv::ORB::create(1000);
  for (size_t i : indices) {
    auto frame = (*source)->render_frame(i);
    EXPECT_TRUE(frame.ok()) << frame.error();
    if (!frame.ok()) continue;
    cv::Mat gray, descriptors;
    std::vector<cv::KeyPoint> keypoints;
    cv::cvtColor(frame->color, gray, cv::COLOR_BGR2GRAY);
    orb->detectAndCompute(gray, cv::noArray(), keypoints, descriptors);
    out.push_back(descriptors);
  }
  return out;
}

const std::vector<cv::Mat>& descriptors() {
  // Frames 0-210 train; 3 and 213 are close to 0 and 210, 500 far from both.
  static const std::vector<cv::Mat> d =
      lap_descriptors({0, 30, 60, 90, 120, 150, 180, 210, 3, 213, 500});
  return d;
}

TEST(PlaceRecognition, TheVocabularyIsDeterministicAndQuantizesToTheNearestWord) {
  const auto& d = descriptors();
  ASSERT_EQ(d.size(), 11u);
  const std::vector<cv::Mat> training(d.begin(), d.begin() + 8);
  const BinaryVocabulary a = BinaryVocabulary::train(training, 1000, 42);
  const BinaryVocabulary b = BinaryVocabulary::train(training, 1000, 42);
  ASSERT_EQ(a.size(), 1000u);
  EXPECT_EQ(a.quantize(d[10]), b.quantize(d[10])) << "same seed, same words";

  // Each descriptor's word is a nearest one: no word is closer in Hamming
  // distance than the one it got.
  const std::vector<uint32_t> words = a.quantize(d[10]);
  ASSERT_EQ(words.size(), static_cast<size_t>(d[10].rows));
  for (int i = 0; i < d[10].rows; ++i) {
    cv::Mat distance;
    cv::batchDistance(d[10].row(i), a.words(), distance, CV_32S, cv::noArray(), cv::NORM_HAMMING);
    double nearest = 0.0;
    cv::minMaxLoc(distance, &nearest);
    ASSERT_EQ(distance.at<int>(0, static_cast<int>(words[i])), static_cast<int>(nearest)) << i;
  }

  const BowVector bag = a.transform(d[10]);
  double total = 0.0;
  for (size_t i = 1; i < bag.size(); ++i) EXPECT_LT(bag[i - 1].first, bag[i].first) << "sorted";
  for (const auto& [word, weight] : bag) {
    EXPECT_LT(word, a.size());
    EXPECT_GT(weight, 0.0f);
    total += weight;
  }
  EXPECT_NEAR(total, 1.0, 1e-5);
  EXPECT_GT(bag.size(), 50u) << "a frame's descriptors spread over many words";

  // Fewer descriptors than words: one word per distinct descriptor at most.
  const BinaryVocabulary small = BinaryVocabulary::train({d[0].rowRange(0, 20)}, 1000, 42);
  EXPECT_LE(small.size(), 20u);
  EXPECT_TRUE(BinaryVocabulary::train({}, 1000, 42).empty());
}

TEST(PlaceRecognition, AViewOfTheSamePlaceScoresHigherThanAnotherPlace) {
  const auto& d = descriptors();
  ASSERT_EQ(d.size(), 11u);
  const BinaryVocabulary vocabulary =
      BinaryVocabulary::train(std::vector<cv::Mat>(d.begin(), d.begin() + 8), 1000, 42);
  const BowVector frame0 = vocabulary.transform(d[0]);
  const BowVector frame3 = vocabulary.transform(d[8]);
  const BowVector frame500 = vocabulary.transform(d[10]);
  EXPECT_NEAR(bow_similarity(frame0, frame0), 1.0, 1e-5);
  const double same_place = bow_similarity(frame0, frame3);
  const double elsewhere = bow_similarity(frame0, frame500);
  std::printf("similarity: frame 0 vs 3: %.3f, vs 500: %.3f\n", same_place, elsewhere);
  EXPECT_GT(same_place, 1.5 * elsewhere);
  EXPECT_EQ(bow_similarity(frame0, {}), 0.0);
}

TEST(PlaceRecognition, TheDatabaseFindsTheKeyframeOfThePlaceAndKeepsToOlderOnes) {
  const auto& d = descriptors();
  ASSERT_EQ(d.size(), 11u);
  const BinaryVocabulary vocabulary =
      BinaryVocabulary::train(std::vector<cv::Mat>(d.begin(), d.begin() + 8), 1000, 42);
  PlaceDatabase database;
  // Keyframes 0..7 are frames 0, 30, ..., 210.
  for (KeyframeId id = 0; id < 8; ++id) database.add(id, vocabulary.transform(d[id]));
  EXPECT_EQ(database.size(), 8u);

  const auto near_start = database.query(vocabulary.transform(d[8]), 7, 0.0, 3);
  ASSERT_FALSE(near_start.empty());
  EXPECT_EQ(near_start[0].keyframe, 0u) << "frame 3 looks like keyframe 0 (frame 0)";
  for (size_t i = 1; i < near_start.size(); ++i)
    EXPECT_GE(near_start[i - 1].score, near_start[i].score) << "best first";
  EXPECT_LE(near_start.size(), 3u);

  const auto near_140 = database.query(vocabulary.transform(d[9]), 7, 0.0, 1);
  ASSERT_EQ(near_140.size(), 1u);
  EXPECT_EQ(near_140[0].keyframe, 7u) << "frame 213 looks like keyframe 7 (frame 210)";

  // Only keyframes up to max_id: the newest are never their own loop.
  for (const auto& c : database.query(vocabulary.transform(d[9]), 4, 0.0, 8))
    EXPECT_LE(c.keyframe, 4u);
  // A score floor nothing reaches.
  EXPECT_TRUE(database.query(vocabulary.transform(d[9]), 7, 1.01, 8).empty());
}

}  // namespace
}  // namespace rgbd::slam
