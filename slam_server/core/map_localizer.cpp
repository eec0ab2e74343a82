#include "slam_server/core/map_localizer.hpp"

#include <algorithm>
#include <unordered_set>

namespace rgbd::slam {

MapLocalizer::MapLocalizer(Config config, CameraIntrinsics camera, StageTimings& timings)
    : config_(std::move(config)),
      camera_(std::move(camera)),
      timings_(timings),
      log_(get_logger("slam.localizer")) {}

void MapLocalizer::refine(const FeatureMap& map, Tracks& tracks, Localization& at,
                          const PosePrior* prior, bool blurred) const {
  Points3 p_world, p_cam;
  Information3 information;
  std::vector<int> index;
  for (size_t i = 0; i < tracks.size(); ++i) {
    const Track& t = tracks[i];
    if (t.feature == kNoFeature || !t.has_depth) continue;
    const MapFeature* f = map.find(t.feature);
    if (!f) continue;
    p_world.push_back(f->p_world);
    p_cam.push_back(t.p_cam);
    information.push_back(t.information);
    index.push_back(static_cast<int>(i));
  }
  PoseRefinementConfig refinement = config_.refinement;
  if (blurred)
    refinement.min_inlier_share =
        std::max(refinement.min_inlier_share, refinement.blurred_min_inlier_share);
  auto refined = refine_pose(at.T_world_cam, p_world, p_cam, information, refinement, prior);
  if (!refined) {
    if (at.failure.empty()) at.failure = "map: " + refined.error();
    at.map_matches = 0;
    return;
  }
  at.T_world_cam = refined->T_world_cam;
  at.map_matches = refined->inliers;
  // A track that disagrees with the map has slid off its feature: drop it.
  std::vector<bool> drop(tracks.size(), false);
  for (size_t k = 0; k < index.size(); ++k) drop[index[k]] = !refined->inlier[k];
  remove_tracks(tracks, drop);
  log_->debug("refine: {} candidates, {} inliers, mean chi2 {:.2f}", index.size(), refined->inliers,
              refined->mean_chi2);
}

void MapLocalizer::match_untracked(const FeatureMap& map, FrameKeypointSet& k,
                                   const DepthSampler& depth, Tracks& tracks, Localization& at,
                                   std::mt19937& rng) const {
  ScopedTimer timer(timings_, "frontend.guided");
  const std::unordered_set<FeatureId> tracked = tracked_features(tracks);
  const std::vector<GuidedMatch> matches =
      map.match_guided(at.T_world_cam, camera_, k.free_only(), tracked, config_.matching);
  if (matches.empty()) return;

  // Clean the candidates: RANSAC in 3-D (map point -> camera point) when there
  // are enough of them, and agreement with the current pose always.
  Points3 src, dst;
  for (const GuidedMatch& m : matches) {
    src.push_back(map.find(m.feature)->p_world);
    dst.push_back(k.prepared.p_cam[m.keypoint]);
  }
  std::vector<bool> accept(matches.size(), true);
  if (static_cast<int>(matches.size()) >= config_.ransac.min_inliers) {
    RansacConfig rc = config_.ransac;
    rc.min_inlier_ratio = 0.0;
    auto consensus = estimate_rigid_ransac(src, dst, rc, rng);
    if (consensus) {
      std::fill(accept.begin(), accept.end(), false);
      for (int i : consensus->inliers) accept[i] = true;
    }
  }
  const Pose T_cam_world = at.T_world_cam.inverse();
  const double t2 = config_.ransac.inlier_distance_m * config_.ransac.inlier_distance_m;
  int added = 0;
  for (size_t i = 0; i < matches.size(); ++i) {
    if (!accept[i] || (T_cam_world * src[i] - dst[i]).squaredNorm() > t2) continue;
    const GuidedMatch& m = matches[i];
    tracks.push_back({k.keypoints[m.keypoint].pt, dst[i], true, m.feature,
                      depth.information_at(k.prepared.px_undistorted[m.keypoint], dst[i].z())});
    k.free[m.keypoint] = false;
    ++added;
  }
  at.guided_matches += added;
  // As before the split: a frame with guided matches from an earlier call
  // refines again even when this call added none.
  if (at.guided_matches > 0) refine(map, tracks, at);
}

bool MapLocalizer::reanchor(const FeatureMap& map, FrameKeypointSet& keypoints,
                            const DepthSampler& depth, uint64_t sequence, Tracks& tracks,
                            Localization& at, std::mt19937& rng) const {
  ScopedTimer timer(timings_, "frontend.reanchor");
  auto found = descriptor_pose(map, keypoints.prepared, nullptr, config_.relocalization.search,
                               config_.ransac, rng);
  if (!found) return false;
  Localization candidate;
  candidate.T_world_cam = found->T_world_cam;
  // The map features the tracks follow were matched under the doubted
  // pose; the candidate keeps their image motion only.
  Tracks candidate_tracks = tracks;
  for (Track& t : candidate_tracks) t.feature = kNoFeature;
  FrameKeypointSet candidate_keypoints = keypoints;
  match_untracked(map, candidate_keypoints, depth, candidate_tracks, candidate, rng);
  if (candidate.map_matches < 2 * std::max(at.map_matches, 1) ||
      candidate.map_matches < config_.relocalization.search.min_inliers) {
    log_->debug("frame {}: re-anchoring kept the pose: {} map matches against {}", sequence,
                candidate.map_matches, at.map_matches);
    return false;
  }
  log_->info("frame {}: re-anchored on the map, {} map matches instead of {}", sequence,
             candidate.map_matches, at.map_matches);
  candidate.relocalized = true;
  at = std::move(candidate);
  tracks = std::move(candidate_tracks);
  keypoints = std::move(candidate_keypoints);
  return true;
}

bool MapLocalizer::recover(const FeatureMap& map, FrameKeypointSet& keypoints,
                           const DepthSampler& depth, uint64_t sequence, Tracks& tracks,
                           Localization& at, std::mt19937& rng) const {
  at.map_matches = 0;
  match_untracked(map, keypoints, depth, tracks, at, rng);
  if (at.map_matches == 0 && config_.relocalization.enabled) {
    ScopedTimer timer(timings_, "frontend.relocalize");
    if (auto found = descriptor_pose(map, keypoints.prepared, nullptr,
                                     config_.relocalization.search, config_.ransac, rng)) {
      log_->info("frame {}: relocalized, {} descriptor matches agree", sequence,
                 found->inliers.size());
      at.T_world_cam = found->T_world_cam;
      match_untracked(map, keypoints, depth, tracks, at, rng);
      at.relocalized = at.map_matches > 0;
    } else {
      log_->debug("frame {}: relocalization: {}", sequence, found.error());
    }
  }
  return at.map_matches > 0;
}

}  // namespace rgbd::slam
