#include "slam_server/core/place_recognition.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include <opencv2/features2d.hpp>

namespace rgbd::slam {

namespace {

// Bitwise majority of the rows of `descriptors` listed in `members`.
void majority_row(const cv::Mat& descriptors, const std::vector<int>& members, uchar* out) {
  const int bytes = descriptors.cols;
  std::vector<int> ones(static_cast<size_t>(bytes) * 8, 0);
  for (int m : members) {
    const uchar* row = descriptors.ptr<uchar>(m);
    for (int b = 0; b < bytes; ++b)
      for (int bit = 0; bit < 8; ++bit) ones[b * 8 + bit] += (row[b] >> bit) & 1;
  }
  const int half = static_cast<int>(members.size());
  for (int b = 0; b < bytes; ++b) {
    uchar value = 0;
    for (int bit = 0; bit < 8; ++bit)
      if (2 * ones[b * 8 + bit] > half) value = static_cast<uchar>(value | (1u << bit));
    out[b] = value;
  }
}

}  // namespace

BinaryVocabulary BinaryVocabulary::train(const std::vector<cv::Mat>& images, int words,
                                         uint32_t seed, int iterations) {
  BinaryVocabulary vocabulary;
  std::vector<cv::Mat> non_empty;
  for (const cv::Mat& image : images)
    if (!image.empty()) non_empty.push_back(image);
  if (non_empty.empty() || words < 1) return vocabulary;
  cv::Mat all;
  cv::vconcat(non_empty, all);
  const int n = all.rows;
  const int k = std::min(words, n);

  // k-means++ seeding: each next centre drawn with probability growing with
  // the squared distance to the nearest centre so far.
  std::mt19937 rng(seed);
  cv::Mat centres(k, all.cols, all.type());
  std::vector<double> nearest(n, std::numeric_limits<double>::max());
  int chosen = std::uniform_int_distribution<int>(0, n - 1)(rng);
  for (int c = 0; c < k; ++c) {
    all.row(chosen).copyTo(centres.row(c));
    cv::Mat distance;
    cv::batchDistance(all, centres.row(c), distance, CV_32S, cv::noArray(), cv::NORM_HAMMING);
    double total = 0.0;
    for (int i = 0; i < n; ++i) {
      const double d = distance.at<int>(i, 0);
      nearest[i] = std::min(nearest[i], d * d);
      total += nearest[i];
    }
    if (total <= 0.0) {  // every descriptor is a centre already
      centres = centres.rowRange(0, c + 1).clone();
      break;
    }
    double pick = std::uniform_real_distribution<double>(0.0, total)(rng);
    chosen = n - 1;
    for (int i = 0; i < n; ++i) {
      pick -= nearest[i];
      if (pick <= 0.0 && nearest[i] > 0.0) {
        chosen = i;
        break;
      }
    }
  }

  // k-majority iterations: assign, then each centre the majority of its members.
  cv::BFMatcher matcher(cv::NORM_HAMMING);
  std::vector<int> assignment(n, -1);
  for (int it = 0; it < iterations; ++it) {
    std::vector<cv::DMatch> matches;
    matcher.match(all, centres, matches);
    bool changed = false;
    std::vector<std::vector<int>> members(centres.rows);
    for (const cv::DMatch& m : matches) {
      if (assignment[m.queryIdx] != m.trainIdx) changed = true;
      assignment[m.queryIdx] = m.trainIdx;
      members[m.trainIdx].push_back(m.queryIdx);
    }
    if (!changed) break;
    for (int c = 0; c < centres.rows; ++c)
      if (!members[c].empty()) majority_row(all, members[c], centres.ptr<uchar>(c));
  }
  vocabulary.centres_ = centres;

  // idf from the training images: words in every image carry no weight.
  std::vector<int> images_with(centres.rows, 0);
  for (const cv::Mat& image : non_empty) {
    std::vector<uint32_t> w = vocabulary.quantize(image);
    std::sort(w.begin(), w.end());
    w.erase(std::unique(w.begin(), w.end()), w.end());
    for (uint32_t word : w) ++images_with[word];
  }
  const double count = static_cast<double>(non_empty.size());
  vocabulary.idf_.resize(centres.rows);
  for (int c = 0; c < centres.rows; ++c)
    vocabulary.idf_[c] = static_cast<float>(std::log(count / std::max(1, images_with[c])));
  return vocabulary;
}

std::vector<uint32_t> BinaryVocabulary::quantize(const cv::Mat& descriptors) const {
  std::vector<uint32_t> words;
  if (descriptors.empty() || centres_.empty()) return words;
  std::vector<cv::DMatch> matches;
  cv::BFMatcher(cv::NORM_HAMMING).match(descriptors, centres_, matches);
  words.resize(descriptors.rows);
  for (const cv::DMatch& m : matches) words[m.queryIdx] = static_cast<uint32_t>(m.trainIdx);
  return words;
}

BowVector BinaryVocabulary::transform(const cv::Mat& descriptors) const {
  std::vector<uint32_t> words = quantize(descriptors);
  std::sort(words.begin(), words.end());
  BowVector bow;
  double total = 0.0;
  for (size_t i = 0; i < words.size();) {
    size_t j = i;
    while (j < words.size() && words[j] == words[i]) ++j;
    const float weight = static_cast<float>(j - i) * idf_[words[i]];
    if (weight > 0.0f) {
      bow.emplace_back(words[i], weight);
      total += weight;
    }
    i = j;
  }
  for (auto& entry : bow) entry.second = static_cast<float>(entry.second / total);
  return bow;
}

double bow_similarity(const BowVector& a, const BowVector& b) {
  double score = 0.0;
  size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (a[i].first < b[j].first) {
      ++i;
    } else if (b[j].first < a[i].first) {
      ++j;
    } else {
      score += std::min(a[i].second, b[j].second);
      ++i;
      ++j;
    }
  }
  return score;
}

void PlaceDatabase::add(KeyframeId id, BowVector bow) {
  const size_t index = bows_.size();
  for (const auto& [word, weight] : bow) {
    if (word >= inverted_.size()) inverted_.resize(word + 1);
    inverted_[word].emplace_back(index, weight);
  }
  bows_.emplace_back(id, std::move(bow));
}

std::vector<PlaceDatabase::Candidate> PlaceDatabase::query(const BowVector& bow, KeyframeId max_id,
                                                           double min_score, size_t count) const {
  // The L1 score through the inverted index: only shared words add to it.
  std::vector<double> score(bows_.size(), 0.0);
  for (const auto& [word, weight] : bow) {
    if (word >= inverted_.size()) continue;
    for (const auto& [index, other] : inverted_[word]) score[index] += std::min(weight, other);
  }
  std::vector<Candidate> candidates;
  for (size_t i = 0; i < bows_.size(); ++i)
    if (bows_[i].first <= max_id && score[i] >= min_score && score[i] > 0.0)
      candidates.push_back({bows_[i].first, score[i]});
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& a, const Candidate& b) {
    return a.score != b.score ? a.score > b.score : a.keyframe < b.keyframe;
  });
  if (candidates.size() > count) candidates.resize(count);
  return candidates;
}

}  // namespace rgbd::slam
