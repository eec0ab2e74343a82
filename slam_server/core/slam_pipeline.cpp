#include "slam_server/core/slam_pipeline.hpp"

#include "common/logging.hpp"

namespace rgbd::slam {

namespace {

Tracker::Config tracker_config(const FrontendConfig& c) {
  return {c.tracker, c.depth, c.ransac, c.noise};
}

MapLocalizer::Config localizer_config(const FrontendConfig& c) {
  return {c.refinement, c.matching, c.relocalization, c.ransac};
}

KeyframePolicy::Config policy_config(const FrontendConfig& c) {
  return {c.keyframes, c.blur_gating, c.tracker.min_tracks};
}

Pose make_pose(const Eigen::Quaterniond& q, const Eigen::Vector3d& t) {
  Pose T = Pose::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() = t;
  return T;
}

}  // namespace

SlamPipeline::SlamPipeline(const SlamConfig& config, const CameraIntrinsics& camera,
                           bool keep_frame_results, RobotDescription robot)
    : config_(config.frontend),
      rng_(config.frontend.seed),
      tracker_(tracker_config(config.frontend), camera, timings_),
      localizer_(localizer_config(config.frontend), camera, timings_),
      policy_(policy_config(config.frontend)),
      builder_(config.frontend.keyframe_builder, config.frontend.tracker.target_tracks),
      backend_(config.backend),
      loop_closer_(
          config.frontend.loop_closure, camera, config.frontend.noise, config.frontend.ransac,
          config.frontend.seed, [this] { return backend_.latest(); },
          [this](LoopConstraint loop) { return backend_.submit_loop(std::move(loop)); }),
      dense_(config.frontend.dense, camera),
      map_frame_(std::move(robot)),
      keep_frame_results_(keep_frame_results) {}

SlamPipeline::~SlamPipeline() {
  // The loop closer's thread hands loops to the back-end: it stops first.
  loop_closer_.finish();
}

FrameResult SlamPipeline::process(const RgbdFrame& frame) {
  // The stages work on the newest optimized map from here on.
  apply_newest_snapshot();
  FrameOutput out;
  {
    ScopedTimer timer(timings_, "frontend.frame");
    out = track_frame(frame);
  }
  hand_over(out);
  if (out.result.status != TrackingStatus::kLost) {
    if (Status up =
            map_frame_.observe(frame.stamp_ns, out.result.T_world_cam, frame.specific_force_cam);
        !up) {
      ++counters_.gravity_refused;
      if (map_frame_status_) map_frame_status_ = up;
    }
  }
  count(out.result);
  record_pose(out.result);
  if (keep_frame_results_) results_.push_back(out.result);
  return out.result;
}

void SlamPipeline::apply_newest_snapshot() {
  const auto snapshot = backend_.latest();
  if (!snapshot || !map_.apply(*snapshot)) return;
  ++counters_.snapshots_applied;
  // The previous frame hangs off the reference keyframe: move it with it.
  auto it = map_.T_world_kf.find(reference_.id);
  if (initialized_ && it != map_.T_world_kf.end())
    T_world_previous_ = orthonormalized(it->second * reference_.T_kf_previous);
}

SlamPipeline::FrameOutput SlamPipeline::track_frame(const RgbdFrame& frame) {
  FrameOutput out;
  FrameResult& result = out.result;
  result.sequence = frame.sequence;
  result.stamp_ns = frame.stamp_ns;

  PreparedFrame prepared = tracker_.prepare(frame);
  {
    ScopedTimer timer(timings_, "frontend.sharpness");
    const KeyframePolicy::Sharpness sharpness = policy_.judge_sharpness(frame, prepared.gray);
    result.sharpness = sharpness.score;
    result.blurred = sharpness.blurred;
  }
  const DepthSampler depth = tracker_.depth(prepared);
  dense_measurement_.reset();
  if (config_.dense.enabled) {
    ScopedTimer timer(timings_, "frontend.dense_prepare");
    dense_frame_ = dense_.prepare(prepared.gray, frame.depth, frame.depth_units_per_metre,
                                  prepared.T_color_depth);
  }
  if (!initialized_) {
    // The first frame is the map's origin and its first keyframe.
    result.status = TrackingStatus::kInitialized;
    result.T_world_cam = Pose::Identity();
    T_world_previous_ = Pose::Identity();
    make_keyframe(frame, tracker_.detect(frame, prepared, tracks_), depth, out);
    initialized_ = true;
    tracker_.end_frame(std::move(prepared), frame.stamp_ns, Pose::Identity());
    return out;
  }

  // Lucas-Kanade from the previous image, seeded with the predicted motion, then VO.
  const VoEstimate vo = tracker_.track(frame, prepared, tracks_, rng_);
  result.tracks = vo.tracks;
  result.vo_inliers = vo.inliers;
  get_logger("slam.pipeline")
      ->debug("frame {}: {} tracks after LK, {} VO inliers", frame.sequence, result.tracks,
              result.vo_inliers);

  Localization at = localize(frame, prepared, depth, vo, result);
  refine_dense(at, result);

  // Keyframe decision (covisibility with the reference keyframe, motion, track count).
  const Pose T_world_kf = map_.T_world_kf.at(reference_.id);
  const Pose T_kf_cam = T_world_kf.inverse() * at.T_world_cam;
  const double covisibility =
      reference_.features.empty()
          ? 0.0
          : static_cast<double>(count_tracked(tracks_, reference_.features)) /
                reference_.features.size();
  const KeyframeDecision decision = policy_.decide(result.status, result.blurred, T_kf_cam,
                                                   covisibility, static_cast<int>(tracks_.size()));
  const Pose T_world_previous_old = T_world_previous_;
  if (decision.deferred) {
    result.keyframe_deferred = true;
    defer_keyframe(frame, prepared, depth, at);
  }
  result.T_world_cam = at.T_world_cam;
  result.map_matches = at.map_matches;
  result.guided_matches = at.guided_matches;
  result.relocalized = result.relocalized || at.relocalized;
  result.failure = at.failure;
  if (decision.needed && !decision.deferred) {
    take_keyframe(frame, prepared, depth, at, out);
  } else {
    result.reference_keyframe = reference_.id;
    // A deferred keyframe's guided matching may have refined the pose.
    result.T_kf_cam =
        decision.deferred ? orthonormalized(T_world_kf.inverse() * result.T_world_cam) : T_kf_cam;
    reference_.T_kf_previous = result.T_kf_cam;
    T_world_previous_ = result.T_world_cam;
  }
  // A lost frame, or a jump found by relocalization, says nothing about the motion.
  const bool motion_known = result.status != TrackingStatus::kLost && !result.relocalized;
  tracker_.end_frame(
      std::move(prepared), frame.stamp_ns,
      motion_known ? T_world_previous_old.inverse() * result.T_world_cam : Pose::Identity());
  return out;
}

Localization SlamPipeline::localize(const RgbdFrame& frame, const PreparedFrame& prepared,
                                    const DepthSampler& depth, const VoEstimate& vo,
                                    FrameResult& result) {
  Localization at;
  at.failure = vo.failure;
  at.T_world_cam =
      T_world_previous_ * (vo.ok ? vo.T_previous_current : tracker_.predicted_motion());
  {
    ScopedTimer timer(timings_, "frontend.refine");
    localizer_.refine(map_.features, tracks_, at, nullptr, result.blurred);
  }
  if (config_.relocalization.enabled && vo.ok && !result.blurred &&
      at.map_matches < config_.relocalization.reanchor_below_map_matches) {
    FrameKeypointSet keypoints = tracker_.detect(frame, prepared, tracks_);
    if (localizer_.reanchor(map_.features, keypoints, depth, frame.sequence, tracks_, at, rng_))
      ++counters_.reanchored;
    else
      ++counters_.reanchor_refused;
  }
  if (at.map_matches > 0) {
    result.status = vo.ok ? TrackingStatus::kTracking : TrackingStatus::kMapOnly;
  } else if (vo.ok) {
    result.status = TrackingStatus::kVoOnly;
  } else {
    ScopedTimer timer(timings_, "frontend.recover");
    recover(frame, prepared, depth, at, result);
  }
  at.T_world_cam = orthonormalized(at.T_world_cam);
  return at;
}

void SlamPipeline::refine_dense(Localization& at, const FrameResult& result) {
  if (!config_.dense.enabled || result.status == TrackingStatus::kLost) return;
  const auto reference = dense_references_.find(reference_.id);
  if (reference == dense_references_.end()) return;
  ScopedTimer timer(timings_, "frontend.dense");
  const Pose T_world_kf = map_.T_world_kf.at(reference_.id);
  const Pose guess = (T_world_kf.inverse() * at.T_world_cam).inverse();
  const auto aligned = dense_.align(reference->second, dense_frame_, guess);
  if (!aligned) {
    ++counters_.dense_refused;
    get_logger("slam.pipeline")->debug("frame {}: {}", result.sequence, aligned.error());
    return;
  }
  ++counters_.dense_refined;
  const Pose T_world_dense = orthonormalized(T_world_kf * aligned->T_cur_ref.inverse());
  const Pose moved = at.T_world_cam.inverse() * T_world_dense;
  // A keyframe edge only from a dense pose the features agree with: where
  // they part, one of them is wrong, and the graph must not hear it twice.
  if (moved.translation().norm() <= config_.dense.keyframe_edge_max_disagreement_m &&
      rotation_deg(moved) <= config_.dense.keyframe_edge_max_disagreement_deg)
    dense_measurement_ = DenseMeasurement{reference_.id, aligned->T_cur_ref, aligned->information};
  get_logger("slam.pipeline")
      ->debug("frame {}: dense moved {:.2f} mm {:.3f} deg, {} px, sigma {:.1f} grey {:.4f} m",
              result.sequence, moved.translation().norm() * 1e3, rotation_deg(moved),
              aligned->points, aligned->photometric_sigma, aligned->depth_sigma_at_1m);
  if (config_.dense.information_scale <= 0.0 || at.map_matches == 0) {
    at.T_world_cam = T_world_dense;
    return;
  }
  // Both measurements in one solve: the map's features and the dense pose.
  PosePrior prior;
  prior.T_cam_world = T_world_dense.inverse();
  prior.information = aligned->information * config_.dense.information_scale;
  localizer_.refine(map_.features, tracks_, at, &prior, result.blurred);
}

void SlamPipeline::recover(const RgbdFrame& frame, const PreparedFrame& prepared,
                           const DepthSampler& depth, Localization& at, FrameResult& result) {
  // VO and the map both refused these tracks: nothing in them is trusted.
  tracks_.clear();
  at.T_world_cam = T_world_previous_;
  FrameKeypointSet keypoints = tracker_.detect(frame, prepared, tracks_);
  const bool found =
      localizer_.recover(map_.features, keypoints, depth, frame.sequence, tracks_, at, rng_);
  // Fresh keypoints with depth give the next frame's VO something to track,
  // map features or not.
  add_vo_tracks(keypoints, depth, config_.tracker.target_tracks, tracks_);
  if (found) {
    result.status = TrackingStatus::kMapOnly;
  } else {
    result.status = TrackingStatus::kLost;
    at.T_world_cam = T_world_previous_;
  }
}

void SlamPipeline::defer_keyframe(const RgbdFrame& frame, const PreparedFrame& prepared,
                                  const DepthSampler& depth, Localization& at) {
  // Too few tracks to carry VO to the next sharp frame: top them up, with map
  // features found by guided matching first (they keep the pose tied to the
  // map), then fresh keypoints; the map itself is left alone.
  if (static_cast<int>(tracks_.size()) >= config_.tracker.min_tracks) return;
  ScopedTimer timer(timings_, "frontend.keyframe");
  FrameKeypointSet keypoints = tracker_.detect(frame, prepared, tracks_);
  localizer_.match_untracked(map_.features, keypoints, depth, tracks_, at, rng_);
  at.T_world_cam = orthonormalized(at.T_world_cam);
  add_vo_tracks(keypoints, depth, config_.tracker.target_tracks, tracks_);
}

void SlamPipeline::take_keyframe(const RgbdFrame& frame, const PreparedFrame& prepared,
                                 const DepthSampler& depth, Localization& at, FrameOutput& out) {
  ScopedTimer timer(timings_, "frontend.keyframe");
  FrameResult& result = out.result;
  // VO-only tracks give way to keypoints that can become map features.
  std::vector<bool> vo_only(tracks_.size());
  for (size_t i = 0; i < tracks_.size(); ++i) vo_only[i] = tracks_[i].feature == kNoFeature;
  remove_tracks(tracks_, vo_only);
  // ORB over the whole image: descriptors for guided matching, candidates
  // for new features and tracks.
  FrameKeypointSet keypoints = tracker_.detect(frame, prepared, tracks_);
  localizer_.match_untracked(map_.features, keypoints, depth, tracks_, at, rng_);
  result.T_world_cam = orthonormalized(at.T_world_cam);
  result.map_matches = at.map_matches;
  result.guided_matches = at.guided_matches;
  result.failure = at.failure;
  if (const auto revisited = policy_.revisited(map_, result.T_world_cam, tracks_)) {
    revisit_keyframe(*revisited, keypoints, depth, result);
  } else {
    make_keyframe(frame, keypoints, depth, out);
  }
}

void SlamPipeline::make_keyframe(const RgbdFrame& frame, const FrameKeypointSet& keypoints,
                                 const DepthSampler& depth, FrameOutput& out) {
  FrameResult& result = out.result;
  std::optional<KeyframeBuilder::Previous> previous;
  if (initialized_) previous = KeyframeBuilder::Previous{reference_.id, result.vo_inliers};
  LoopKeyframe loop;
  if (config_.loop_closure.enabled) {
    // What a loop may claim: the keypoints no track of an older feature holds.
    loop.keypoints = keypoints.free_only();
    loop.tracked = tracked_features(tracks_);
  }
  BuiltKeyframe built =
      builder_.build(frame.stamp_ns, result.T_world_cam, previous, keypoints, depth, tracks_, map_);
  const KeyframeId id = built.update.keyframe.id;
  if (previous && dense_measurement_ && dense_measurement_->reference == previous->id &&
      config_.dense.keyframe_edge_scale > 0.0) {
    PoseConstraint edge;
    edge.from = previous->id;
    edge.to = id;
    edge.T_from_to = dense_measurement_->T_cur_ref.inverse();
    edge.information = dense_measurement_->information * config_.dense.keyframe_edge_scale;
    built.update.pose_constraints.push_back(edge);
  }
  get_logger("slam.pipeline")
      ->debug("keyframe {}: {} orb, {} guided, {} re-observed, {} new", id,
              keypoints.keypoints.size(), result.guided_matches, built.reobserved,
              built.new_features);
  result.new_features = built.new_features;
  result.is_keyframe = true;
  result.reference_keyframe = id;
  result.T_kf_cam = Pose::Identity();
  reference_ = Reference{id, built.features, Pose::Identity()};
  T_world_previous_ = result.T_world_cam;
  if (config_.dense.enabled) {
    constexpr size_t kDenseReferencesKept = 256;
    dense_references_[id] = dense_.reference(dense_frame_);
    if (dense_references_.size() > kDenseReferencesKept)
      dense_references_.erase(dense_references_.begin());
  }
  policy_.keyframe_taken();
  if (config_.loop_closure.enabled) {
    loop.id = id;
    loop.sequence = frame.sequence;
    loop.T_world_kf = result.T_world_cam;
    loop.features = built.features;
    for (const GraphFeature& f : built.update.new_features)
      loop.new_features.push_back(*map_.features.find(f.id));
    out.loop_keyframe = std::move(loop);
  }
  out.keyframe = std::move(built.update);
}

void SlamPipeline::revisit_keyframe(KeyframeId id, const FrameKeypointSet& keypoints,
                                    const DepthSampler& depth, FrameResult& result) {
  add_vo_tracks(keypoints, depth, config_.tracker.target_tracks, tracks_);
  get_logger("slam.pipeline")
      ->debug("frame {}: revisits keyframe {} ({} tracks)", result.sequence, id, tracks_.size());
  result.revisit = true;
  result.reference_keyframe = id;
  result.T_kf_cam = orthonormalized(map_.T_world_kf.at(id).inverse() * result.T_world_cam);
  // Covisibility from here on counts what the frame sees of the keyframe,
  // so the next keyframe decision starts from 1 as after a new keyframe.
  const std::unordered_set<FeatureId> tracked = tracked_features(tracks_);
  reference_ = Reference{id, {}, result.T_kf_cam};
  for (FeatureId f : map_.keyframe_features.at(id))
    if (tracked.count(f)) reference_.features.push_back(f);
  T_world_previous_ = result.T_world_cam;
  policy_.keyframe_taken();
}

void SlamPipeline::hand_over(FrameOutput& out) {
  if (!out.keyframe) return;
  const uint64_t sequence = out.result.sequence;
  const Status submitted = backend_.submit(std::move(*out.keyframe));
  if (!submitted) {
    ++counters_.rejected_keyframes;
    get_logger("slam.pipeline")
        ->warn("keyframe of frame {} refused: {}", sequence, submitted.error());
    // Not in the map: nobody downstream (the node publishes keyframes)
    // may take it for one, and no loop may name it.
    out.result.is_keyframe = false;
    return;
  }
  ++counters_.keyframes;
  if (out.loop_keyframe) loop_closer_.add(std::move(*out.loop_keyframe));
}

void SlamPipeline::count(const FrameResult& result) {
  ++counters_.frames;
  if (result.revisit) ++counters_.revisits;
  if (result.relocalized) ++counters_.relocalizations;
  if (result.blurred) ++counters_.blurred;
  if (result.keyframe_deferred) ++counters_.deferred_keyframes;
  switch (result.status) {
    case TrackingStatus::kInitialized:
    case TrackingStatus::kTracking:
      ++counters_.tracking;
      break;
    case TrackingStatus::kVoOnly:
      ++counters_.vo_only;
      break;
    case TrackingStatus::kMapOnly:
      ++counters_.map_only;
      break;
    case TrackingStatus::kLost:
      ++counters_.lost;
      break;
  }
  if (result.failure.rfind("vo:", 0) == 0) ++counters_.vo_failures;
}

void SlamPipeline::record_pose(const FrameResult& result) {
  FramePose& p = poses_.emplace_back();
  p.stamp_ns = result.stamp_ns;
  p.reference_keyframe = result.reference_keyframe;
  p.q_kf_cam = Eigen::Quaterniond(result.T_kf_cam.linear());
  p.t_kf_cam = result.T_kf_cam.translation();
  p.q_world_cam = Eigen::Quaterniond(result.T_world_cam.linear());
  p.t_world_cam = result.T_world_cam.translation();
}

PipelineCounters SlamPipeline::counters() const {
  PipelineCounters c = counters_;
  c.loop_closures = loop_closer_.stats().loops;
  return c;
}

Status SlamPipeline::finish() {
  loop_closer_.finish();
  return backend_.finish();
}

Pose SlamPipeline::pose_in(const MapSnapshot* snapshot, KeyframeId reference, const Pose& T_kf_cam,
                           const Pose& T_world_cam) {
  if (snapshot) {
    auto it = snapshot->T_world_kf.find(reference);
    if (it != snapshot->T_world_kf.end()) return it->second * T_kf_cam;
  }
  return T_world_cam;
}

Pose SlamPipeline::optimized_pose(const FrameResult& result) const {
  return pose_in(backend_.latest().get(), result.reference_keyframe, result.T_kf_cam,
                 result.T_world_cam);
}

Trajectory SlamPipeline::trajectory() const {
  const auto snapshot = backend_.latest();
  Trajectory trajectory;
  trajectory.reserve(poses_.size());
  for (const FramePose& p : poses_) {
    trajectory.push_back({p.stamp_ns, pose_in(snapshot.get(), p.reference_keyframe,
                                              make_pose(p.q_kf_cam, p.t_kf_cam),
                                              make_pose(p.q_world_cam, p.t_world_cam))});
  }
  return trajectory;
}

Trajectory SlamPipeline::map_trajectory() const {
  Trajectory trajectory = this->trajectory();
  for (StampedPose& p : trajectory) p.T_world_cam = map_frame_.T_map_camera(p.T_world_cam);
  return trajectory;
}

}  // namespace rgbd::slam
