#include "slam_server/core/keyframe_builder.hpp"

#include <algorithm>

#include "slam_server/core/depth_noise_model.hpp"

namespace rgbd::slam {

KeyframeBuilder::KeyframeBuilder(KeyframeBuilderConfig config, int target_tracks)
    : config_(std::move(config)), target_tracks_(target_tracks) {}

BuiltKeyframe KeyframeBuilder::build(int64_t stamp_ns, const Pose& T_world_kf,
                                     const std::optional<Previous>& previous,
                                     const FrameKeypointSet& keypoints, const DepthSampler& depth,
                                     Tracks& tracks, TrackingMap& map) {
  const KeyframeId id = next_id_++;
  BuiltKeyframe out;
  GraphKeyframe& kf = out.update.keyframe;
  kf.id = id;
  kf.stamp_ns = stamp_ns;
  kf.T_world_kf = T_world_kf;
  kf.fixed = !previous;  // the first keyframe holds the gauge
  map.T_world_kf[id] = T_world_kf;

  measure_tracked_features(id, tracks, map.features, out);
  out.reobserved = static_cast<int>(out.update.measurements.size());
  add_new_features(id, T_world_kf, keypoints, depth, tracks, map.features, out);

  // Too few re-observations leave the keyframe weakly tied: add the VO edge.
  if (previous && out.reobserved < config_.pose_edge_below_measurements) {
    PoseConstraint c;
    c.from = previous->id;
    c.to = id;
    c.T_from_to = map.T_world_kf[previous->id].inverse() * T_world_kf;
    auto info = vo_edge_information(std::max(3, previous->vo_inliers), 0.01);
    if (info) c.information = *info;
    out.update.pose_constraints.push_back(c);
  }
  map.keyframe_features[id] = out.features;
  return out;
}

void KeyframeBuilder::measure_tracked_features(KeyframeId id, const Tracks& tracks,
                                               FeatureMap& features, BuiltKeyframe& out) const {
  for (const Track& t : tracks) {
    if (t.feature == kNoFeature || !t.has_depth) continue;
    out.update.measurements.push_back({id, t.feature, t.p_cam, t.information});
    out.features.push_back(t.feature);
    if (MapFeature* f = features.find(t.feature)) ++f->observations;
  }
}

void KeyframeBuilder::add_new_features(KeyframeId id, const Pose& T_world_kf,
                                       const FrameKeypointSet& k, const DepthSampler& depth,
                                       Tracks& tracks, FeatureMap& features,
                                       BuiltKeyframe& out) const {
  // Free keypoints with depth, strongest first, until the tracks are topped up.
  std::vector<int> order;
  for (size_t i = 0; i < k.keypoints.size(); ++i)
    if (k.free[i] && k.prepared.has_depth[i]) order.push_back(static_cast<int>(i));
  std::sort(order.begin(), order.end(),
            [&](int a, int b) { return k.keypoints[a].response > k.keypoints[b].response; });
  const int wanted = std::max(
      0, std::min(config_.max_new_features, target_tracks_ - static_cast<int>(tracks.size())));
  const double min_sep2 = config_.min_new_feature_distance_m * config_.min_new_feature_distance_m;
  std::vector<Eigen::Vector3d> accepted;
  for (int i : order) {
    if (static_cast<int>(accepted.size()) >= wanted) break;
    const Eigen::Vector3d& p = k.prepared.p_cam[i];
    const bool too_close = std::any_of(accepted.begin(), accepted.end(), [&](const auto& q) {
      return (p - q).squaredNorm() < min_sep2;
    });
    if (too_close) continue;
    accepted.push_back(p);
    const FeatureId feature =
        features.add(id, T_world_kf * p, k.prepared.descriptors.row(i), k.keypoints[i].octave);
    out.update.new_features.push_back({feature, id, p});
    const Eigen::Matrix3d information = depth.information_at(k.prepared.px_undistorted[i], p.z());
    out.update.measurements.push_back({id, feature, p, information});
    tracks.push_back({k.keypoints[i].pt, p, true, feature, information});
    out.features.push_back(feature);
  }
  out.new_features = static_cast<int>(accepted.size());
}

}  // namespace rgbd::slam
