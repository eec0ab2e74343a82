#include "slam_server/core/feature_map.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/features2d.hpp>

namespace rgbd::slam {

FeatureId FeatureMap::add(KeyframeId anchor, const Eigen::Vector3d& p_world,
                          const cv::Mat& descriptor, int octave) {
  MapFeature f;
  f.id = next_id_++;
  f.anchor = anchor;
  f.p_world = p_world;
  f.descriptor = descriptor.clone();
  f.octave = octave;
  features_.emplace(f.id, f);
  return f.id;
}

void FeatureMap::insert(MapFeature feature) {
  next_id_ = std::max(next_id_, feature.id + 1);
  const FeatureId id = feature.id;
  features_.insert_or_assign(id, std::move(feature));
}

const MapFeature* FeatureMap::find(FeatureId id) const {
  auto it = features_.find(id);
  return it == features_.end() ? nullptr : &it->second;
}

MapFeature* FeatureMap::find(FeatureId id) {
  auto it = features_.find(id);
  return it == features_.end() ? nullptr : &it->second;
}

void FeatureMap::apply_snapshot(const MapSnapshot& snapshot) {
  for (const auto& [id, p_world] : snapshot.p_world) {
    auto it = features_.find(id);
    if (it != features_.end()) it->second.p_world = p_world;
  }
}

namespace {

// Buckets keypoints on a coarse grid so a window search touches few of them.
class KeypointGrid {
 public:
  KeypointGrid(const std::vector<cv::Point2f>& px, int width, int height, double cell)
      : cell_(cell),
        cols_(std::max(1, static_cast<int>(std::ceil(width / cell)))),
        rows_(std::max(1, static_cast<int>(std::ceil(height / cell)))),
        cells_(static_cast<size_t>(cols_) * rows_) {
    for (size_t i = 0; i < px.size(); ++i) {
      const int c = std::clamp(static_cast<int>(px[i].x / cell_), 0, cols_ - 1);
      const int r = std::clamp(static_cast<int>(px[i].y / cell_), 0, rows_ - 1);
      cells_[static_cast<size_t>(r) * cols_ + c].push_back(static_cast<int>(i));
    }
  }
  template <typename Visit>
  void visit(double u, double v, double radius, Visit visit_index) const {
    const int c0 = std::max(0, static_cast<int>((u - radius) / cell_));
    const int c1 = std::min(cols_ - 1, static_cast<int>((u + radius) / cell_));
    const int r0 = std::max(0, static_cast<int>((v - radius) / cell_));
    const int r1 = std::min(rows_ - 1, static_cast<int>((v + radius) / cell_));
    for (int r = r0; r <= r1; ++r)
      for (int c = c0; c <= c1; ++c)
        for (int i : cells_[static_cast<size_t>(r) * cols_ + c]) visit_index(i);
  }

 private:
  double cell_;
  int cols_, rows_;
  std::vector<std::vector<int>> cells_;
};

}  // namespace

std::vector<GuidedMatch> FeatureMap::match_guided(const Pose& T_world_cam,
                                                  const CameraIntrinsics& camera,
                                                  const FrameKeypoints& keypoints,
                                                  const std::unordered_set<FeatureId>& skip,
                                                  const GuidedMatchingConfig& config) const {
  std::vector<GuidedMatch> best_for_keypoint(keypoints.px_undistorted.size());
  if (keypoints.px_undistorted.empty()) return {};
  const KeypointGrid grid(keypoints.px_undistorted, camera.width, camera.height,
                          std::max(8.0, config.search_radius_px));
  const Pose T_cam_world = T_world_cam.inverse();
  const double r2 = config.search_radius_px * config.search_radius_px;
  const double sphere2 = config.search_sphere_m * config.search_sphere_m;

  for (const auto& entry : features_) {
    // Not a structured binding: C++17 does not let the lambda below capture one (clang refuses).
    const auto& id = entry.first;
    const auto& feature = entry.second;
    if (skip.count(id)) continue;
    const Eigen::Vector3d p_cam = T_cam_world * feature.p_world;
    if (p_cam.z() < 0.1 || p_cam.z() > config.max_depth_m) continue;
    const Eigen::Vector2d px = camera.project(p_cam);
    if (!camera.in_image(px)) continue;
    int best = INT32_MAX, second = INT32_MAX, best_index = -1;
    grid.visit(px.x(), px.y(), config.search_radius_px, [&](int i) {
      const double du = keypoints.px_undistorted[i].x - px.x();
      const double dv = keypoints.px_undistorted[i].y - px.y();
      if (du * du + dv * dv > r2) return;
      if (std::abs(keypoints.octave[i] - feature.octave) > config.octave_tolerance) return;
      if (!keypoints.has_depth[i] || (keypoints.p_cam[i] - p_cam).squaredNorm() > sphere2) return;
      const int d = static_cast<int>(
          cv::norm(feature.descriptor, keypoints.descriptors.row(i), cv::NORM_HAMMING));
      if (d < best) {
        second = best;
        best = d;
        best_index = i;
      } else if (d < second) {
        second = d;
      }
    });
    if (best_index < 0 || best > config.max_hamming) continue;
    if (second != INT32_MAX && best > config.ratio * second) continue;
    GuidedMatch& slot = best_for_keypoint[best_index];
    if (slot.feature == kNoFeature || best < slot.distance) slot = {id, best_index, best};
  }
  std::vector<GuidedMatch> matches;
  for (const GuidedMatch& m : best_for_keypoint)
    if (m.feature != kNoFeature) matches.push_back(m);
  return matches;
}

std::vector<GuidedMatch> FeatureMap::match_by_descriptor(
    const FrameKeypoints& keypoints, int max_hamming, double ratio,
    const std::vector<FeatureId>* among) const {
  std::vector<int> query_rows;
  for (size_t i = 0; i < keypoints.has_depth.size(); ++i)
    if (keypoints.has_depth[i]) query_rows.push_back(static_cast<int>(i));
  std::vector<const MapFeature*> candidates;
  if (among) {
    for (FeatureId id : *among)
      if (const MapFeature* f = find(id)) candidates.push_back(f);
  } else {
    for (const auto& [id, feature] : features_) candidates.push_back(&feature);
  }
  if (query_rows.empty() || candidates.size() < 2) return {};
  cv::Mat query(static_cast<int>(query_rows.size()), keypoints.descriptors.cols,
                keypoints.descriptors.type());
  for (size_t r = 0; r < query_rows.size(); ++r)
    keypoints.descriptors.row(query_rows[r]).copyTo(query.row(static_cast<int>(r)));
  std::vector<FeatureId> ids;
  ids.reserve(candidates.size());
  cv::Mat train(static_cast<int>(candidates.size()), query.cols, query.type());
  for (const MapFeature* feature : candidates) {
    feature->descriptor.copyTo(train.row(static_cast<int>(ids.size())));
    ids.push_back(feature->id);
  }
  std::vector<std::vector<cv::DMatch>> knn;
  cv::BFMatcher(cv::NORM_HAMMING).knnMatch(query, train, knn, 2);
  std::unordered_map<FeatureId, GuidedMatch> best_for_feature;
  for (const std::vector<cv::DMatch>& pair : knn) {
    if (pair.size() < 2) continue;
    const int d = static_cast<int>(pair[0].distance);
    if (d > max_hamming || pair[0].distance > ratio * pair[1].distance) continue;
    const FeatureId id = ids[pair[0].trainIdx];
    auto [it, inserted] =
        best_for_feature.try_emplace(id, GuidedMatch{id, query_rows[pair[0].queryIdx], d});
    if (!inserted && d < it->second.distance) it->second = {id, query_rows[pair[0].queryIdx], d};
  }
  std::vector<GuidedMatch> matches;
  matches.reserve(best_for_feature.size());
  for (const auto& [id, m] : best_for_feature) matches.push_back(m);
  // Deterministic order (the hash map's is not) for a seeded RANSAC.
  std::sort(matches.begin(), matches.end(),
            [](const GuidedMatch& a, const GuidedMatch& b) { return a.feature < b.feature; });
  return matches;
}

}  // namespace rgbd::slam
