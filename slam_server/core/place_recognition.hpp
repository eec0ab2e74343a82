#pragma once

#include <cstdint>
#include <optional>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "slam_server/core/graph_types.hpp"

namespace rgbd::slam {

// A keyframe's appearance as a bag of binary words: (word, weight) pairs
// sorted by word, weights tf-idf and summing to 1.
using BowVector = std::vector<std::pair<uint32_t, float>>;

// A flat vocabulary of binary words: k-majority clusters of ORB descriptors
// (k-means with Hamming distance, centres by bitwise majority vote), with
// an idf weight per word from the training images. Flat, not a tree as in
// DBoW2: with a few hundred to a few thousand words, a brute-force Hamming
// search of every descriptor against every word takes about a millisecond
// per keyframe, and the vocabulary can be trained online from the first
// keyframes of the run, in milliseconds.
class BinaryVocabulary {
 public:
  // Trains `words` words from the descriptors of `images` (one CV_8U matrix,
  // one row per descriptor, per training image). Deterministic for a seed.
  // Fewer distinct descriptors than words give fewer words.
  static BinaryVocabulary train(const std::vector<cv::Mat>& images, int words, uint32_t seed,
                                int iterations = 8);

  size_t size() const { return static_cast<size_t>(centres_.rows); }
  bool empty() const { return centres_.empty(); }
  // The words' descriptors, one row per word.
  const cv::Mat& words() const { return centres_; }

  // The word of each descriptor row.
  std::vector<uint32_t> quantize(const cv::Mat& descriptors) const;
  // The bag of words of one image's descriptors (empty without descriptors).
  BowVector transform(const cv::Mat& descriptors) const;

 private:
  cv::Mat centres_;         // one row per word
  std::vector<float> idf_;  // per word: log(training images / images with the word)
};

// Similarity of two bags of words in [0, 1]: 1 - |a - b|_1 / 2 (DBoW2's L1
// score), which for vectors summing to 1 is the sum of the smaller weights.
double bow_similarity(const BowVector& a, const BowVector& b);

// The keyframes' bags of words behind an inverted index (word -> keyframes).
class PlaceDatabase {
 public:
  void add(KeyframeId id, BowVector bow);
  size_t size() const { return bows_.size(); }

  struct Candidate {
    KeyframeId keyframe = 0;
    double score = 0.0;
  };
  // The `count` keyframes with id <= max_id most similar to `bow`, best
  // first, scoring at least min_score; only keyframes sharing a word are scored.
  std::vector<Candidate> query(const BowVector& bow, KeyframeId max_id, double min_score,
                               size_t count) const;

 private:
  std::vector<std::pair<KeyframeId, BowVector>> bows_;  // in order of addition
  // word -> (index into bows_, the word's weight there)
  std::vector<std::vector<std::pair<size_t, float>>> inverted_;
};

}  // namespace rgbd::slam
