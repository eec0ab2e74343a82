#include "slam_server/core/loop_detector.hpp"

#include "slam_server/core/frame_result.hpp"

namespace rgbd::slam {

LoopDetector::LoopDetector(LoopClosureConfig config, CameraIntrinsics camera,
                           DepthNoiseConfig noise, RansacConfig ransac, uint32_t seed,
                           StageTimings& timings)
    : config_(std::move(config)),
      camera_(std::move(camera)),
      noise_(noise),
      ransac_(ransac),
      seed_(seed),
      log_(get_logger("slam.loops")),
      timings_(timings),
      rng_(seed) {}

void LoopDetector::train_vocabulary() {
  ScopedTimer timer(timings_, "loop.train");
  std::vector<cv::Mat> images;
  for (const auto& entry : untrained_) images.push_back(entry.second);
  vocabulary_ = BinaryVocabulary::train(images, config_.vocabulary_words, seed_);
  for (const auto& [kf, descriptors] : untrained_)
    places_.add(kf, vocabulary_.transform(descriptors));
  log_->info("place recognition: {} words trained on {} keyframes", vocabulary_.size(),
             untrained_.size());
  untrained_.clear();
  counts_.vocabulary_words = vocabulary_.size();
}

std::optional<LoopDetection> LoopDetector::add(LoopKeyframe& keyframe, const MapSnapshot* snapshot,
                                               bool query) {
  const KeyframeId id = keyframe.id;
  map_.T_world_kf[id] = keyframe.T_world_kf;
  map_.keyframe_features[id] = keyframe.features;
  for (MapFeature& f : keyframe.new_features) map_.features.insert(std::move(f));
  if (snapshot) map_.apply(*snapshot);
  ++counts_.keyframes;
  if (vocabulary_.empty()) {
    // Online vocabulary: the first keyframes' descriptors, then their bags.
    untrained_.emplace_back(id, keyframe.keypoints.descriptors.clone());
    if (static_cast<int>(untrained_.size()) >= config_.training_keyframes) train_vocabulary();
    return std::nullopt;
  }
  BowVector bow;
  {
    ScopedTimer timer(timings_, "loop.bow");
    bow = vocabulary_.transform(keyframe.keypoints.descriptors);
  }
  std::optional<LoopDetection> loop;
  if (query && id >= static_cast<KeyframeId>(config_.min_keyframe_gap)) {
    ScopedTimer timer(timings_, "loop.query");
    loop = find_loop(keyframe, bow);
  }
  places_.add(id, std::move(bow));
  return loop;
}

std::optional<LoopDetection> LoopDetector::find_loop(const LoopKeyframe& keyframe,
                                                     const BowVector& bow) {
  const KeyframeId id = keyframe.id;
  const auto candidates = places_.query(bow, id - static_cast<KeyframeId>(config_.min_keyframe_gap),
                                        config_.min_score, static_cast<size_t>(config_.candidates));
  ++counts_.queries;
  for (const PlaceDatabase::Candidate& candidate : candidates) {
    const auto features = map_.keyframe_features.find(candidate.keyframe);
    if (features == map_.keyframe_features.end() || features->second.empty()) continue;
    int seen = 0;
    for (FeatureId f : features->second) seen += keyframe.tracked.count(f) ? 1 : 0;
    if (seen > config_.max_covisibility * features->second.size()) continue;
    ++counts_.verifications;
    auto loop = descriptor_pose(map_.features, keyframe.keypoints, &features->second,
                                config_.verification, ransac_, rng_);
    if (!loop) {
      log_->debug("keyframe {}: loop candidate {} (score {:.3f}) refused: {}", id,
                  candidate.keyframe, candidate.score, loop.error());
      continue;
    }
    const Pose correction = keyframe.T_world_kf.inverse() * loop->T_world_cam;
    log_->info(
        "keyframe {}: closes a loop with keyframe {} (score {:.3f}, {} inliers, rmse {:.1f} "
        "mm); the drift it corrects: {:.1f} mm, {:.2f} deg",
        id, candidate.keyframe, candidate.score, loop->inliers.size(), loop->inlier_rmse_m * 1e3,
        correction.translation().norm() * 1e3, rotation_deg(correction));
    LoopDetection detection;
    LoopConstraint& constraint = detection.constraint;
    constraint.keyframe = id;
    constraint.loop_keyframe = candidate.keyframe;
    for (const GuidedMatch& m : loop->inliers) {
      const Eigen::Vector3d& p = keyframe.keypoints.p_cam[m.keypoint];
      const cv::Point2f& px = keyframe.keypoints.px_undistorted[m.keypoint];
      const auto info = point_information(camera_, px.x, px.y, p.z(), noise_);
      constraint.measurements.push_back(
          {id, m.feature, p, info ? *info : Eigen::Matrix3d::Identity()});
    }
    PoseConstraint& edge = constraint.edge;
    edge.from = candidate.keyframe;
    edge.to = id;
    edge.T_from_to = map_.T_world_kf.at(candidate.keyframe).inverse() * loop->T_world_cam;
    auto info = vo_edge_information(static_cast<int>(loop->inliers.size()), loop->inlier_rmse_m);
    if (info) edge.information = *info;
    LoopRecord& record = detection.record;
    record.keyframe = id;
    record.sequence = keyframe.sequence;
    record.loop_keyframe = candidate.keyframe;
    record.inliers = static_cast<int>(loop->inliers.size());
    record.score = candidate.score;
    record.correction_m = correction.translation().norm();
    record.correction_deg = rotation_deg(correction);
    return detection;
  }
  return std::nullopt;
}

}  // namespace rgbd::slam
