#include "slam_server/core/frontend.hpp"

#include <algorithm>
#include <cmath>
#include <unordered_set>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "common/sharpness.hpp"

namespace rgbd::slam {

const char* to_string(TrackingStatus status) {
  switch (status) {
    case TrackingStatus::kInitialized:
      return "initialized";
    case TrackingStatus::kTracking:
      return "tracking";
    case TrackingStatus::kVoOnly:
      return "vo_only";
    case TrackingStatus::kMapOnly:
      return "map_only";
    case TrackingStatus::kLost:
      return "lost";
  }
  return "unknown";
}

namespace {

double rotation_deg(const Pose& T) {
  return Eigen::AngleAxisd(T.linear()).angle() * 180.0 / M_PI;
}

// Poses are derived from each other frame after frame (keyframe-relative,
// re-anchored after every solve), and Isometry3d::inverse() assumes an exact
// rotation, so rounding is never corrected and accumulates. On a replay
// looping back to its first frame (a jump of the camera) it was seen to grow
// until keyframe quaternions were off unit length by 0.4 % and poses turned
// non-finite. Projecting each new pose back onto a rotation stops that.
Pose orthonormalized(const Pose& T) {
  Pose out = T;
  out.linear() = Eigen::Quaterniond(T.linear()).normalized().toRotationMatrix();
  return out;
}

}  // namespace

Frontend::Frontend(FrontendConfig config, CameraIntrinsics camera)
    : config_(std::move(config)),
      camera_(std::move(camera)),
      log_(get_logger("slam.frontend")),
      rng_(config_.seed) {
  const TrackerConfig& t = config_.tracker;
  orb_ = cv::ORB::create(t.orb_features, t.orb_scale_factor, t.orb_levels, 31, 0, 2,
                         cv::ORB::HARRIS_SCORE, 31, t.orb_fast_threshold);
}

bool Frontend::depth_at(const cv::Mat& depth, double units_per_metre, const cv::Point2f& px,
                        double* z) const {
  const int u = static_cast<int>(std::lround(px.x));
  const int v = static_cast<int>(std::lround(px.y));
  if (u < 1 || v < 1 || u >= depth.cols - 1 || v >= depth.rows - 1) return false;
  const uint16_t raw = depth.at<uint16_t>(v, u);
  if (raw == 0) return false;
  const double d = raw / units_per_metre;
  if (d < config_.depth.min_m || d > config_.depth.max_m) return false;
  // A point on a depth edge mixes foreground and background: skip it.
  const double max_jump = config_.depth.max_edge_jump * d;
  for (int dv = -1; dv <= 1; ++dv) {
    const uint16_t* row = depth.ptr<uint16_t>(v + dv);
    for (int du = -1; du <= 1; ++du) {
      const uint16_t n = row[u + du];
      if (n == 0 || std::abs(n / units_per_metre - d) > max_jump) return false;
    }
  }
  *z = d;
  return true;
}

Pose Frontend::depth_to_color_motion(const RgbdFrame& frame) const {
  if (!config_.depth.compensate_time_offset || previous_stamp_ns_ == 0 ||
      frame.stamp_ns <= previous_stamp_ns_ || frame.depth_stamp_ns == frame.stamp_ns)
    return Pose::Identity();
  const double fraction = static_cast<double>(frame.stamp_ns - frame.depth_stamp_ns) /
                          static_cast<double>(frame.stamp_ns - previous_stamp_ns_);
  // T_previous_motion_ maps current points into the previous frame; its
  // inverse carries an earlier view forward in time, scaled to the offset.
  const Pose forward = T_previous_motion_.inverse();
  const Eigen::AngleAxisd rotation(forward.linear());
  Pose T = Pose::Identity();
  T.linear() = Eigen::AngleAxisd(rotation.angle() * fraction, rotation.axis()).toRotationMatrix();
  T.translation() = forward.translation() * fraction;
  return T;
}

bool Frontend::point_at(const RgbdFrame& frame, const cv::Point2f& px,
                        const cv::Point2f& px_undistorted, Eigen::Vector3d* p_cam) const {
  double z = 0.0;
  if (!depth_at(frame.depth, frame.depth_units_per_metre, px, &z)) return false;
  // Only the depth moves: the pixel is the colour image's, already at the
  // colour time.
  const Eigen::Vector3d p_depth_time = camera_.backproject(px_undistorted.x, px_undistorted.y, z);
  const double z_color_time = (T_color_depth_ * p_depth_time).z();
  if (z_color_time < config_.depth.min_m) return false;
  *p_cam = camera_.backproject(px_undistorted.x, px_undistorted.y, z_color_time);
  return true;
}

Eigen::Matrix3d Frontend::information_at(const cv::Point2f& px_undistorted, double z) const {
  auto info = point_information(camera_, px_undistorted.x, px_undistorted.y, z, config_.noise);
  return info ? *info : Eigen::Matrix3d::Identity();
}

void Frontend::measure_depth(const RgbdFrame& frame, std::vector<Track>& tracks) const {
  std::vector<cv::Point2f> px;
  px.reserve(tracks.size());
  for (const Track& t : tracks) px.push_back(t.px);
  const std::vector<cv::Point2f> undistorted = undistort_pixels(camera_, px);
  for (size_t i = 0; i < tracks.size(); ++i) {
    Track& t = tracks[i];
    t.has_depth = point_at(frame, t.px, undistorted[i], &t.p_cam);
    if (t.has_depth) t.information = information_at(undistorted[i], t.p_cam.z());
  }
}

void Frontend::apply_snapshot(const MapSnapshot& snapshot) {
  if (snapshot.version <= applied_version_) return;
  map_.apply_snapshot(snapshot);
  for (const auto& [id, T] : snapshot.T_world_kf) T_world_kf_[id] = T;
  // The previous frame hangs off the last keyframe: move it with it.
  auto it = T_world_kf_.find(last_keyframe_);
  if (initialized_ && it != T_world_kf_.end())
    T_world_previous_ = orthonormalized(it->second * T_kf_previous_);
  if (unsolved_loop_ && snapshot.T_world_kf.count(*unsolved_loop_)) unsolved_loop_.reset();
  applied_version_ = snapshot.version;
}

std::unordered_set<FeatureId> Frontend::tracked_features() const {
  std::unordered_set<FeatureId> tracked;
  for (const Track& t : tracks_)
    if (t.feature != kNoFeature) tracked.insert(t.feature);
  return tracked;
}

int Frontend::measured_from_last_keyframe() const {
  const std::unordered_set<FeatureId> tracked = tracked_features();
  int still = 0;
  for (FeatureId f : last_keyframe_features_) still += tracked.count(f) ? 1 : 0;
  return still;
}

bool Frontend::blurred(const RgbdFrame& frame, const cv::Mat& gray, FrameResult& result) {
  const BlurGatingConfig& bc = config_.blur_gating;
  // Scored here only for the gate (about 1 ms a frame); the agent's score,
  // when the frame has one, is reported either way.
  result.sharpness = frame.sharpness;
  if (!bc.enabled) return false;
  if (!(result.sharpness > 0.0f)) result.sharpness = sharpness_score(gray);
  recent_sharpness_.push_back(result.sharpness);
  while (static_cast<int>(recent_sharpness_.size()) > bc.window_frames)
    recent_sharpness_.pop_front();
  const float reference = *std::max_element(recent_sharpness_.begin(), recent_sharpness_.end());
  result.blurred = result.sharpness < bc.min_relative_sharpness * reference;
  return result.blurred;
}

FrameResult Frontend::process(const RgbdFrame& frame, KeyframeUpdate* update, bool* made_keyframe) {
  *made_keyframe = false;
  FrameResult result;
  result.sequence = frame.sequence;
  result.stamp_ns = frame.stamp_ns;

  cv::Mat gray;
  std::vector<cv::Mat> pyramid;
  {
    ScopedTimer timer(timings_, "frontend.preprocess");
    cv::cvtColor(frame.color, gray, cv::COLOR_BGR2GRAY);
    const cv::Size window(config_.tracker.lk_window_px, config_.tracker.lk_window_px);
    cv::buildOpticalFlowPyramid(gray, pyramid, window, config_.tracker.lk_levels, true);
  }
  {
    ScopedTimer timer(timings_, "frontend.sharpness");
    blurred(frame, gray, result);
  }

  T_color_depth_ = depth_to_color_motion(frame);
  if (!initialized_) {
    result.status = TrackingStatus::kInitialized;
    result.T_world_cam = Pose::Identity();
    T_world_previous_ = Pose::Identity();
    make_keyframe(frame, detect_keypoints(frame, gray), result, update);
    *made_keyframe = true;
    initialized_ = true;
    previous_pyramid_ = std::move(pyramid);
    previous_stamp_ns_ = frame.stamp_ns;
    return result;
  }

  // Lucas-Kanade from the previous image, seeded with the predicted motion.
  {
    ScopedTimer timer(timings_, "frontend.track");
    track_features(pyramid);
  }
  {
    ScopedTimer timer(timings_, "frontend.depth");
    measure_depth(frame, tracks_);
  }
  result.tracks = static_cast<int>(tracks_.size());

  // Visual odometry: the previous camera's 3-D points against the current ones.
  Pose T_world_guess = T_world_previous_ * T_previous_motion_;
  bool vo_ok = false;
  {
    ScopedTimer timer(timings_, "frontend.ransac");
    Points3 src, dst;
    std::vector<int> index;
    for (size_t i = 0; i < tracks_.size(); ++i) {
      const Track& t = tracks_[i];
      if (!t.previous_has_depth || !t.has_depth) continue;
      src.push_back(t.p_cam);
      dst.push_back(t.previous_p_cam);
      index.push_back(static_cast<int>(i));
    }
    auto vo = estimate_rigid_ransac(src, dst, config_.ransac, rng_);
    if (vo) {
      vo_ok = true;
      result.vo_inliers = static_cast<int>(vo->inliers.size());
      T_world_guess = T_world_previous_ * vo->T_dst_src;
      // Tracks that moved against the consensus are unreliable: drop them.
      std::vector<bool> drop(tracks_.size(), false);
      for (int k : index) drop[k] = true;
      for (int k : vo->inliers) drop[index[k]] = false;
      remove_tracks(drop);
    } else {
      result.failure = "vo: " + vo.error();
    }
  }

  log_->debug("frame {}: {} tracks after LK, {} VO inliers", frame.sequence, result.tracks,
              result.vo_inliers);
  result.T_world_cam = T_world_guess;
  {
    ScopedTimer timer(timings_, "frontend.refine");
    refine_against_map(result);
  }
  if (result.map_matches > 0) {
    result.status = vo_ok ? TrackingStatus::kTracking : TrackingStatus::kMapOnly;
  } else if (vo_ok) {
    result.status = TrackingStatus::kVoOnly;
  } else {
    ScopedTimer timer(timings_, "frontend.recover");
    recover(frame, gray, result);
  }

  result.T_world_cam = orthonormalized(result.T_world_cam);
  // Keyframe decision (covisibility with the last keyframe, motion, track count).
  const auto kf_it = T_world_kf_.find(last_keyframe_);
  const Pose T_kf_cam = kf_it->second.inverse() * result.T_world_cam;
  ++frames_since_keyframe_;
  const double covisibility =
      last_keyframe_features_.empty()
          ? 0.0
          : static_cast<double>(measured_from_last_keyframe()) / last_keyframe_features_.size();
  const KeyframeConfig& kc = config_.keyframes;
  const bool need_keyframe =
      result.status != TrackingStatus::kLost &&
      (covisibility < kc.min_covisibility || T_kf_cam.translation().norm() > kc.max_translation_m ||
       rotation_deg(T_kf_cam) > kc.max_rotation_deg ||
       static_cast<int>(tracks_.size()) < config_.tracker.min_tracks ||
       frames_since_keyframe_ >= static_cast<uint64_t>(kc.max_frames_between));

  const Pose T_world_previous_old = T_world_previous_;
  // A blurred frame does not become a keyframe; the next sharp one will
  // (or, after max_deferred_frames, whichever comes).
  const bool defer =
      need_keyframe && result.blurred && deferred_frames_ < config_.blur_gating.max_deferred_frames;
  deferred_frames_ = defer ? deferred_frames_ + 1 : 0;
  if (defer) {
    result.keyframe_deferred = true;
    // Too few tracks to carry VO to that frame: top them up, with map
    // features found by guided matching first (they keep the pose tied to
    // the map), then fresh keypoints; the map itself is left alone.
    if (static_cast<int>(tracks_.size()) < config_.tracker.min_tracks) {
      ScopedTimer timer(timings_, "frontend.keyframe");
      KeyframeKeypoints keypoints = detect_keypoints(frame, gray);
      match_untracked_features(keypoints, result);
      result.T_world_cam = orthonormalized(result.T_world_cam);
      add_vo_tracks(keypoints);
    }
  }
  if (need_keyframe && !defer) {
    ScopedTimer timer(timings_, "frontend.keyframe");
    // VO-only tracks give way to keypoints that can become map features.
    std::vector<bool> vo_only(tracks_.size());
    for (size_t i = 0; i < tracks_.size(); ++i) vo_only[i] = tracks_[i].feature == kNoFeature;
    remove_tracks(vo_only);
    // ORB over the whole image: descriptors for guided matching, candidates
    // for new features and tracks.
    KeyframeKeypoints keypoints = detect_keypoints(frame, gray);
    match_untracked_features(keypoints, result);
    result.T_world_cam = orthonormalized(result.T_world_cam);
    if (const auto revisited = revisited_keyframe(result.T_world_cam)) {
      revisit_keyframe(*revisited, keypoints, result);
    } else {
      make_keyframe(frame, std::move(keypoints), result, update);
      *made_keyframe = true;
    }
  } else {
    result.reference_keyframe = last_keyframe_;
    // A deferred keyframe's guided matching may have refined the pose.
    result.T_kf_cam =
        defer ? orthonormalized(kf_it->second.inverse() * result.T_world_cam) : T_kf_cam;
    T_kf_previous_ = result.T_kf_cam;
    T_world_previous_ = result.T_world_cam;
  }
  T_previous_motion_ = T_world_previous_old.inverse() * result.T_world_cam;
  // A lost frame, or a jump found by relocalization, says nothing about the motion.
  if (result.status == TrackingStatus::kLost || result.relocalized)
    T_previous_motion_ = Pose::Identity();
  previous_pyramid_ = std::move(pyramid);
  previous_stamp_ns_ = frame.stamp_ns;
  return result;
}

void Frontend::track_features(const std::vector<cv::Mat>& pyramid) {
  if (tracks_.empty()) return;
  std::vector<cv::Point2f> from, to;
  from.reserve(tracks_.size());
  for (const Track& t : tracks_) from.push_back(t.px);

  // Predict where each point lands with the last motion (constant velocity);
  // it keeps Lucas-Kanade inside its basin during fast rotations.
  const Pose T_cur_prev = T_previous_motion_.inverse();
  to = from;
  for (size_t i = 0; i < tracks_.size(); ++i) {
    if (!tracks_[i].has_depth) continue;
    const Eigen::Vector3d p = T_cur_prev * tracks_[i].p_cam;
    if (p.z() <= 0.1) continue;
    // Shift the distorted position by the undistorted displacement: exact
    // enough near the image centre and harmless elsewhere (LK refines it).
    const Eigen::Vector2d was = camera_.project(tracks_[i].p_cam);
    const Eigen::Vector2d now = camera_.project(p);
    to[i] = cv::Point2f(static_cast<float>(from[i].x + now.x() - was.x()),
                        static_cast<float>(from[i].y + now.y() - was.y()));
  }

  const TrackerConfig& tc = config_.tracker;
  const cv::Size window(tc.lk_window_px, tc.lk_window_px);
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, tc.lk_iterations,
                                  tc.lk_epsilon);
  std::vector<uint8_t> status;
  std::vector<float> error;
  cv::calcOpticalFlowPyrLK(previous_pyramid_, pyramid, from, to, status, error, window,
                           tc.lk_levels, criteria, cv::OPTFLOW_USE_INITIAL_FLOW);
  std::vector<uint8_t> back_status(status.size(), 1);
  std::vector<cv::Point2f> back;
  if (tc.max_forward_backward_px > 0.0) {
    back = from;
    cv::calcOpticalFlowPyrLK(pyramid, previous_pyramid_, to, back, back_status, error, window,
                             tc.lk_levels, criteria, cv::OPTFLOW_USE_INITIAL_FLOW);
  }
  const double border = tc.image_border_px;
  std::vector<Track> kept;
  kept.reserve(tracks_.size());
  for (size_t i = 0; i < tracks_.size(); ++i) {
    if (!status[i] || !back_status[i]) continue;
    if (to[i].x < border || to[i].y < border || to[i].x >= camera_.width - border ||
        to[i].y >= camera_.height - border)
      continue;
    if (tc.max_forward_backward_px > 0.0) {
      const cv::Point2f d = back[i] - from[i];
      if (d.dot(d) > tc.max_forward_backward_px * tc.max_forward_backward_px) continue;
    }
    Track t = tracks_[i];
    t.previous_p_cam = t.p_cam;
    t.previous_has_depth = t.has_depth;
    t.px = to[i];
    kept.push_back(t);
  }
  tracks_.swap(kept);
}

void Frontend::remove_tracks(const std::vector<bool>& drop) {
  size_t kept = 0;
  for (size_t i = 0; i < tracks_.size(); ++i)
    if (!drop[i]) tracks_[kept++] = tracks_[i];
  tracks_.resize(kept);
}

void Frontend::refine_against_map(FrameResult& result) {
  Points3 p_world, p_cam;
  Information3 information;
  std::vector<int> index;
  for (size_t i = 0; i < tracks_.size(); ++i) {
    const Track& t = tracks_[i];
    if (t.feature == kNoFeature || !t.has_depth) continue;
    const MapFeature* f = map_.find(t.feature);
    if (!f) continue;
    p_world.push_back(f->p_world);
    p_cam.push_back(t.p_cam);
    information.push_back(t.information);
    index.push_back(static_cast<int>(i));
  }
  auto refined = refine_pose(result.T_world_cam, p_world, p_cam, information, config_.refinement);
  if (!refined) {
    if (result.failure.empty()) result.failure = "map: " + refined.error();
    result.map_matches = 0;
    return;
  }
  result.T_world_cam = refined->T_world_cam;
  result.map_matches = refined->inliers;
  // A track that disagrees with the map has slid off its feature: drop it.
  std::vector<bool> drop(tracks_.size(), false);
  for (size_t k = 0; k < index.size(); ++k) drop[index[k]] = !refined->inlier[k];
  remove_tracks(drop);
  log_->debug("refine: {} candidates, {} inliers, mean chi2 {:.2f}", index.size(), refined->inliers,
              refined->mean_chi2);
}

Frontend::KeyframeKeypoints Frontend::detect_keypoints(const RgbdFrame& frame,
                                                       const cv::Mat& gray) {
  KeyframeKeypoints k;
  {
    ScopedTimer timer(timings_, "frontend.orb");
    orb_->detectAndCompute(gray, cv::noArray(), k.keypoints, k.prepared.descriptors);
  }
  const size_t n = k.keypoints.size();
  std::vector<cv::Point2f> px;
  px.reserve(n);
  for (const cv::KeyPoint& kp : k.keypoints) px.push_back(kp.pt);
  k.prepared.px_undistorted = undistort_pixels(camera_, px);
  k.prepared.octave.resize(n);
  k.prepared.p_cam.resize(n);
  k.prepared.has_depth.resize(n);
  for (size_t i = 0; i < n; ++i) {
    k.prepared.octave[i] = k.keypoints[i].octave;
    k.prepared.has_depth[i] =
        point_at(frame, k.keypoints[i].pt, k.prepared.px_undistorted[i], &k.prepared.p_cam[i]);
  }
  // Keypoints on top of an existing track add nothing new.
  k.free.assign(n, true);
  cv::Mat occupied = cv::Mat::zeros(camera_.height, camera_.width, CV_8U);
  const int r = static_cast<int>(std::ceil(config_.tracker.min_keypoint_distance_px));
  for (const Track& t : tracks_) cv::circle(occupied, t.px, r, cv::Scalar(255), cv::FILLED);
  for (size_t i = 0; i < n; ++i) {
    const int u = std::clamp(static_cast<int>(k.keypoints[i].pt.x), 0, camera_.width - 1);
    const int v = std::clamp(static_cast<int>(k.keypoints[i].pt.y), 0, camera_.height - 1);
    if (occupied.at<uint8_t>(v, u)) k.free[i] = false;
  }
  return k;
}

void Frontend::match_untracked_features(KeyframeKeypoints& k, FrameResult& result) {
  ScopedTimer timer(timings_, "frontend.guided");
  const std::unordered_set<FeatureId> tracked = tracked_features();
  FrameKeypoints candidates = k.prepared;
  for (size_t i = 0; i < k.keypoints.size(); ++i)
    if (!k.free[i]) candidates.has_depth[i] = false;
  const std::vector<GuidedMatch> matches =
      map_.match_guided(result.T_world_cam, camera_, candidates, tracked, config_.matching);
  if (matches.empty()) return;

  // Clean the candidates: RANSAC in 3-D (map point -> camera point) when there
  // are enough of them, and agreement with the current pose always.
  Points3 src, dst;
  for (const GuidedMatch& m : matches) {
    src.push_back(map_.find(m.feature)->p_world);
    dst.push_back(k.prepared.p_cam[m.keypoint]);
  }
  std::vector<bool> accept(matches.size(), true);
  if (static_cast<int>(matches.size()) >= config_.ransac.min_inliers) {
    RansacConfig rc = config_.ransac;
    rc.min_inlier_ratio = 0.0;
    auto consensus = estimate_rigid_ransac(src, dst, rc, rng_);
    if (consensus) {
      std::fill(accept.begin(), accept.end(), false);
      for (int i : consensus->inliers) accept[i] = true;
    }
  }
  const Pose T_cam_world = result.T_world_cam.inverse();
  const double t2 = config_.ransac.inlier_distance_m * config_.ransac.inlier_distance_m;
  for (size_t i = 0; i < matches.size(); ++i) {
    if (!accept[i] || (T_cam_world * src[i] - dst[i]).squaredNorm() > t2) continue;
    const GuidedMatch& m = matches[i];
    tracks_.push_back({k.keypoints[m.keypoint].pt, dst[i], true, m.feature,
                       information_at(k.prepared.px_undistorted[m.keypoint], dst[i].z())});
    k.free[m.keypoint] = false;
    ++result.guided_matches;
  }
  if (result.guided_matches > 0) refine_against_map(result);
}

void Frontend::measure_tracked_features(KeyframeId id, KeyframeUpdate* update) {
  last_keyframe_features_.clear();
  for (const Track& t : tracks_) {
    if (t.feature == kNoFeature || !t.has_depth) continue;
    update->measurements.push_back({id, t.feature, t.p_cam, t.information});
    last_keyframe_features_.push_back(t.feature);
    if (MapFeature* f = map_.find(t.feature)) ++f->observations;
  }
}

int Frontend::add_new_features(KeyframeId id, const Pose& T_world_kf, const KeyframeKeypoints& k,
                               KeyframeUpdate* update) {
  // Free keypoints with depth, strongest first, until the tracks are topped up.
  std::vector<int> order;
  for (size_t i = 0; i < k.keypoints.size(); ++i)
    if (k.free[i] && k.prepared.has_depth[i]) order.push_back(static_cast<int>(i));
  std::sort(order.begin(), order.end(),
            [&](int a, int b) { return k.keypoints[a].response > k.keypoints[b].response; });
  const int wanted =
      std::max(0, std::min(config_.keyframes.max_new_features,
                           config_.tracker.target_tracks - static_cast<int>(tracks_.size())));
  const double min_sep2 =
      config_.keyframes.min_new_feature_distance_m * config_.keyframes.min_new_feature_distance_m;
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
        map_.add(id, T_world_kf * p, k.prepared.descriptors.row(i), k.keypoints[i].octave);
    update->new_features.push_back({feature, id, p});
    const Eigen::Matrix3d information = information_at(k.prepared.px_undistorted[i], p.z());
    update->measurements.push_back({id, feature, p, information});
    tracks_.push_back({k.keypoints[i].pt, p, true, feature, information});
    last_keyframe_features_.push_back(feature);
  }
  return static_cast<int>(accepted.size());
}

void Frontend::add_vo_tracks(const KeyframeKeypoints& keypoints) {
  for (size_t i = 0; i < keypoints.keypoints.size(); ++i) {
    if (static_cast<int>(tracks_.size()) >= config_.tracker.target_tracks) break;
    if (!keypoints.free[i] || !keypoints.prepared.has_depth[i]) continue;
    const Eigen::Vector3d& p = keypoints.prepared.p_cam[i];
    tracks_.push_back({keypoints.keypoints[i].pt, p, true, kNoFeature,
                       information_at(keypoints.prepared.px_undistorted[i], p.z())});
  }
}

std::optional<KeyframeId> Frontend::revisited_keyframe(const Pose& T_world_cam) const {
  const KeyframeConfig& kc = config_.keyframes;
  if (!kc.reuse_on_revisit || static_cast<int>(tracks_.size()) < config_.tracker.min_tracks)
    return std::nullopt;
  const std::unordered_set<FeatureId> tracked = tracked_features();
  KeyframeId best = 0;
  double best_covisibility = -1.0;
  int near = 0;
  for (const auto& [id, T_world_kf] : T_world_kf_) {
    const Pose T_kf_cam = T_world_kf.inverse() * T_world_cam;
    if (T_kf_cam.translation().norm() > kc.revisit_max_translation_m ||
        rotation_deg(T_kf_cam) > kc.revisit_max_rotation_deg)
      continue;
    const auto features = keyframe_features_.find(id);
    if (features == keyframe_features_.end() || features->second.empty()) continue;
    ++near;
    int seen = 0;
    for (FeatureId f : features->second) seen += tracked.count(f) ? 1 : 0;
    const double covisibility = static_cast<double>(seen) / features->second.size();
    if (covisibility > best_covisibility) {
      best = id;
      best_covisibility = covisibility;
    }
  }
  if (near > 0 && best_covisibility < kc.revisit_min_covisibility) {
    log_->debug("no revisit: {} keyframes near, best covisibility {:.2f} (keyframe {})", near,
                best_covisibility, best);
    return std::nullopt;
  }
  return near > 0 ? std::optional<KeyframeId>(best) : std::nullopt;
}

void Frontend::revisit_keyframe(KeyframeId id, const KeyframeKeypoints& keypoints,
                                FrameResult& result) {
  add_vo_tracks(keypoints);
  log_->debug("frame {}: revisits keyframe {} ({} tracks)", result.sequence, id, tracks_.size());
  result.revisit = true;
  result.reference_keyframe = id;
  result.T_kf_cam = orthonormalized(T_world_kf_.at(id).inverse() * result.T_world_cam);
  last_keyframe_ = id;
  // Covisibility from here on counts what the frame sees of the keyframe,
  // so the next keyframe decision starts from 1 as after a new keyframe.
  const std::unordered_set<FeatureId> tracked = tracked_features();
  last_keyframe_features_.clear();
  for (FeatureId f : keyframe_features_.at(id))
    if (tracked.count(f)) last_keyframe_features_.push_back(f);
  T_kf_previous_ = result.T_kf_cam;
  T_world_previous_ = result.T_world_cam;
  frames_since_keyframe_ = 0;
}

Result<Frontend::DescriptorPose> Frontend::descriptor_pose(const FrameKeypoints& keypoints,
                                                           const std::vector<FeatureId>* among,
                                                           const DescriptorPoseConfig& config) {
  using R = Result<DescriptorPose>;
  const std::vector<GuidedMatch> matches =
      map_.match_by_descriptor(keypoints, config.max_hamming, config.ratio, among);
  if (static_cast<int>(matches.size()) < config.min_inliers)
    return R::failure(std::to_string(matches.size()) + " descriptor matches of " +
                      std::to_string(keypoints.descriptors.rows) + " keypoints against " +
                      std::to_string(among ? among->size() : map_.size()) + " map features");
  Points3 p_world, p_cam;
  for (const GuidedMatch& m : matches) {
    p_world.push_back(map_.find(m.feature)->p_world);
    p_cam.push_back(keypoints.p_cam[m.keypoint]);
  }
  RansacConfig ransac = config_.ransac;
  ransac.hypotheses = config.hypotheses;
  ransac.min_inliers = config.min_inliers;
  ransac.min_inlier_ratio = 0.0;
  ransac.inlier_distance_m = config.inlier_distance_m;
  auto consensus = estimate_rigid_ransac(p_world, p_cam, ransac, rng_);
  if (!consensus)
    return R::failure(consensus.error() + " (" + std::to_string(matches.size()) +
                      " descriptor matches)");
  DescriptorPose pose;
  pose.T_world_cam = orthonormalized(consensus->T_dst_src.inverse());
  for (int i : consensus->inliers) pose.inliers.push_back(matches[i]);
  pose.inlier_rmse_m = consensus->inlier_rmse_m;
  return pose;
}

void Frontend::close_loop(KeyframeId id, KeyframeKeypoints& k, FrameResult& result,
                          KeyframeUpdate* update) {
  const LoopClosureConfig& lc = config_.loop_closure;
  ScopedTimer timer(timings_, "frontend.loop");
  if (vocabulary_.empty()) {
    // Online vocabulary: the first keyframes' descriptors, then their bags.
    untrained_.emplace_back(id, k.prepared.descriptors.clone());
    if (static_cast<int>(untrained_.size()) < lc.training_keyframes) return;
    std::vector<cv::Mat> images;
    for (const auto& entry : untrained_) images.push_back(entry.second);
    vocabulary_ = BinaryVocabulary::train(images, lc.vocabulary_words, config_.seed);
    for (const auto& [kf, descriptors] : untrained_)
      places_.add(kf, vocabulary_.transform(descriptors));
    log_->info("place recognition: {} words trained on {} keyframes", vocabulary_.size(),
               untrained_.size());
    untrained_.clear();
    return;
  }
  BowVector bow = vocabulary_.transform(k.prepared.descriptors);
  if (!unsolved_loop_ && id >= static_cast<KeyframeId>(lc.min_keyframe_gap)) {
    const std::unordered_set<FeatureId> tracked = tracked_features();
    const auto candidates = places_.query(bow, id - static_cast<KeyframeId>(lc.min_keyframe_gap),
                                          lc.min_score, static_cast<size_t>(lc.candidates));
    // Keypoints a track or a new feature may still take.
    FrameKeypoints free = k.prepared;
    for (size_t i = 0; i < k.keypoints.size(); ++i)
      if (!k.free[i]) free.has_depth[i] = false;
    for (const PlaceDatabase::Candidate& candidate : candidates) {
      const auto features = keyframe_features_.find(candidate.keyframe);
      if (features == keyframe_features_.end() || features->second.empty()) continue;
      int seen = 0;
      for (FeatureId f : features->second) seen += tracked.count(f) ? 1 : 0;
      if (seen > lc.max_covisibility * features->second.size()) continue;
      auto loop = descriptor_pose(free, &features->second, lc.verification);
      if (!loop) {
        log_->debug("keyframe {}: loop candidate {} (score {:.3f}) refused: {}", id,
                    candidate.keyframe, candidate.score, loop.error());
        continue;
      }
      const Pose correction = result.T_world_cam.inverse() * loop->T_world_cam;
      log_->info(
          "keyframe {}: closes a loop with keyframe {} (score {:.3f}, {} inliers, rmse {:.1f} "
          "mm); the drift it corrects: {:.1f} mm, {:.2f} deg",
          id, candidate.keyframe, candidate.score, loop->inliers.size(), loop->inlier_rmse_m * 1e3,
          correction.translation().norm() * 1e3, rotation_deg(correction));
      for (const GuidedMatch& m : loop->inliers) {
        const Eigen::Vector3d& p = k.prepared.p_cam[m.keypoint];
        update->measurements.push_back(
            {id, m.feature, p, information_at(k.prepared.px_undistorted[m.keypoint], p.z())});
        k.free[m.keypoint] = false;
      }
      PoseConstraint edge;
      edge.from = candidate.keyframe;
      edge.to = id;
      edge.T_from_to = T_world_kf_.at(candidate.keyframe).inverse() * loop->T_world_cam;
      auto info = vo_edge_information(static_cast<int>(loop->inliers.size()), loop->inlier_rmse_m);
      if (info) edge.information = *info;
      update->pose_constraints.push_back(edge);
      result.loop_closed = true;
      result.loop_keyframe = candidate.keyframe;
      result.loop_inliers = static_cast<int>(loop->inliers.size());
      unsolved_loop_ = id;
      break;
    }
  }
  places_.add(id, std::move(bow));
}

void Frontend::recover(const RgbdFrame& frame, const cv::Mat& gray, FrameResult& result) {
  result.T_world_cam = T_world_previous_;
  result.map_matches = 0;
  // VO and the map both refused these tracks: nothing in them is trusted.
  tracks_.clear();
  KeyframeKeypoints keypoints = detect_keypoints(frame, gray);
  match_untracked_features(keypoints, result);
  if (result.map_matches == 0 && config_.relocalization.enabled) {
    ScopedTimer timer(timings_, "frontend.relocalize");
    if (auto found = descriptor_pose(keypoints.prepared, nullptr, config_.relocalization.search)) {
      log_->info("frame {}: relocalized, {} descriptor matches agree", frame.sequence,
                 found->inliers.size());
      result.T_world_cam = found->T_world_cam;
      match_untracked_features(keypoints, result);
      result.relocalized = result.map_matches > 0;
    } else {
      log_->debug("frame {}: relocalization: {}", frame.sequence, found.error());
    }
  }
  // Fresh keypoints with depth give the next frame's VO something to track,
  // map features or not.
  add_vo_tracks(keypoints);
  if (result.map_matches > 0) {
    result.status = TrackingStatus::kMapOnly;
  } else {
    result.status = TrackingStatus::kLost;
    result.T_world_cam = T_world_previous_;
  }
}

void Frontend::make_keyframe(const RgbdFrame& frame, KeyframeKeypoints keypoints,
                             FrameResult& result, KeyframeUpdate* update) {
  const KeyframeId id = next_keyframe_id_++;
  *update = KeyframeUpdate{};

  GraphKeyframe kf;
  kf.id = id;
  kf.stamp_ns = frame.stamp_ns;
  kf.T_world_kf = result.T_world_cam;
  kf.fixed = !initialized_;  // the first keyframe holds the gauge
  update->keyframe = kf;
  T_world_kf_[id] = kf.T_world_kf;

  measure_tracked_features(id, update);
  const int reobserved = static_cast<int>(update->measurements.size());
  if (config_.loop_closure.enabled) close_loop(id, keypoints, result, update);
  result.new_features = add_new_features(id, kf.T_world_kf, keypoints, update);

  // Too few re-observations leave the keyframe weakly tied: add the VO edge.
  if (initialized_ && reobserved < config_.keyframes.pose_edge_below_measurements) {
    PoseConstraint c;
    c.from = last_keyframe_;
    c.to = id;
    c.T_from_to = T_world_kf_[last_keyframe_].inverse() * kf.T_world_kf;
    auto info = vo_edge_information(std::max(3, result.vo_inliers), 0.01);
    if (info) c.information = *info;
    update->pose_constraints.push_back(c);
  }

  keyframe_features_[id] = last_keyframe_features_;
  log_->debug("keyframe {}: {} orb, {} guided, {} re-observed, {} new", id,
              keypoints.keypoints.size(), result.guided_matches, reobserved, result.new_features);
  result.is_keyframe = true;
  result.reference_keyframe = id;
  result.T_kf_cam = Pose::Identity();
  last_keyframe_ = id;
  T_kf_previous_ = Pose::Identity();
  T_world_previous_ = kf.T_world_kf;
  frames_since_keyframe_ = 0;
}

}  // namespace rgbd::slam
