#include "slam_server/core/tracker.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

namespace rgbd::slam {

Tracker::Tracker(Config config, CameraIntrinsics camera, StageTimings& timings)
    : config_(std::move(config)), camera_(std::move(camera)), timings_(timings) {
  const TrackerConfig& t = config_.tracker;
  orb_ = cv::ORB::create(t.orb_features, t.orb_scale_factor, t.orb_levels, 31, 0, 2,
                         cv::ORB::HARRIS_SCORE, 31, t.orb_fast_threshold);
}

PreparedFrame Tracker::prepare(const RgbdFrame& frame) const {
  PreparedFrame prepared;
  {
    ScopedTimer timer(timings_, "frontend.preprocess");
    cv::cvtColor(frame.color, prepared.gray, cv::COLOR_BGR2GRAY);
    const cv::Size window(config_.tracker.lk_window_px, config_.tracker.lk_window_px);
    cv::buildOpticalFlowPyramid(prepared.gray, prepared.pyramid, window, config_.tracker.lk_levels,
                                true);
  }
  prepared.T_color_depth = depth_to_color_motion(frame);
  return prepared;
}

DepthSampler Tracker::depth(const PreparedFrame& prepared) const {
  return DepthSampler(camera_, config_.depth, config_.noise, prepared.T_color_depth);
}

Pose Tracker::depth_to_color_motion(const RgbdFrame& frame) const {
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

FrameKeypointSet Tracker::detect(const RgbdFrame& frame, const PreparedFrame& prepared,
                                 const Tracks& tracks) const {
  FrameKeypointSet k;
  {
    ScopedTimer timer(timings_, "frontend.orb");
    orb_->detectAndCompute(prepared.gray, cv::noArray(), k.keypoints, k.prepared.descriptors);
  }
  const DepthSampler sampler = depth(prepared);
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
    k.prepared.has_depth[i] = sampler.point_at(frame, k.keypoints[i].pt,
                                               k.prepared.px_undistorted[i], &k.prepared.p_cam[i]);
  }
  // Keypoints on top of an existing track add nothing new.
  k.free.assign(n, true);
  cv::Mat occupied = cv::Mat::zeros(camera_.height, camera_.width, CV_8U);
  const int r = static_cast<int>(std::ceil(config_.tracker.min_keypoint_distance_px));
  for (const Track& t : tracks) cv::circle(occupied, t.px, r, cv::Scalar(255), cv::FILLED);
  for (size_t i = 0; i < n; ++i) {
    const int u = std::clamp(static_cast<int>(k.keypoints[i].pt.x), 0, camera_.width - 1);
    const int v = std::clamp(static_cast<int>(k.keypoints[i].pt.y), 0, camera_.height - 1);
    if (occupied.at<uint8_t>(v, u)) k.free[i] = false;
  }
  return k;
}

VoEstimate Tracker::track(const RgbdFrame& frame, const PreparedFrame& prepared, Tracks& tracks,
                          std::mt19937& rng) {
  {
    ScopedTimer timer(timings_, "frontend.track");
    track_features(prepared.pyramid, tracks);
  }
  {
    ScopedTimer timer(timings_, "frontend.depth");
    measure_depth(frame, depth(prepared), tracks);
  }
  VoEstimate estimate;
  estimate.tracks = static_cast<int>(tracks.size());
  // Visual odometry: the previous camera's 3-D points against the current ones.
  ScopedTimer timer(timings_, "frontend.ransac");
  Points3 src, dst;
  std::vector<int> index;
  for (size_t i = 0; i < tracks.size(); ++i) {
    const Track& t = tracks[i];
    if (!t.previous_has_depth || !t.has_depth) continue;
    src.push_back(t.p_cam);
    dst.push_back(t.previous_p_cam);
    index.push_back(static_cast<int>(i));
  }
  auto vo = estimate_rigid_ransac(src, dst, config_.ransac, rng);
  if (!vo) {
    estimate.failure = "vo: " + vo.error();
    return estimate;
  }
  estimate.ok = true;
  estimate.inliers = static_cast<int>(vo->inliers.size());
  estimate.T_previous_current = vo->T_dst_src;
  // Tracks that moved against the consensus are unreliable: drop them.
  std::vector<bool> drop(tracks.size(), false);
  for (int k : index) drop[k] = true;
  for (int k : vo->inliers) drop[index[k]] = false;
  remove_tracks(tracks, drop);
  return estimate;
}

void Tracker::end_frame(PreparedFrame prepared, int64_t stamp_ns, const Pose& motion) {
  previous_pyramid_ = std::move(prepared.pyramid);
  previous_stamp_ns_ = stamp_ns;
  T_previous_motion_ = motion;
}

void Tracker::track_features(const std::vector<cv::Mat>& pyramid, Tracks& tracks) const {
  if (tracks.empty()) return;
  std::vector<cv::Point2f> from, to;
  from.reserve(tracks.size());
  for (const Track& t : tracks) from.push_back(t.px);

  // Predict where each point lands with the last motion (constant velocity);
  // it keeps Lucas-Kanade inside its basin during fast rotations.
  const Pose T_cur_prev = T_previous_motion_.inverse();
  to = from;
  for (size_t i = 0; i < tracks.size(); ++i) {
    if (!tracks[i].has_depth) continue;
    const Eigen::Vector3d p = T_cur_prev * tracks[i].p_cam;
    if (p.z() <= 0.1) continue;
    // Shift the distorted position by the undistorted displacement: exact
    // enough near the image centre and harmless elsewhere (LK refines it).
    const Eigen::Vector2d was = camera_.project(tracks[i].p_cam);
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
  Tracks kept;
  kept.reserve(tracks.size());
  for (size_t i = 0; i < tracks.size(); ++i) {
    if (!status[i] || !back_status[i]) continue;
    if (to[i].x < border || to[i].y < border || to[i].x >= camera_.width - border ||
        to[i].y >= camera_.height - border)
      continue;
    if (tc.max_forward_backward_px > 0.0) {
      const cv::Point2f d = back[i] - from[i];
      if (d.dot(d) > tc.max_forward_backward_px * tc.max_forward_backward_px) continue;
    }
    Track t = tracks[i];
    t.previous_p_cam = t.p_cam;
    t.previous_has_depth = t.has_depth;
    t.px = to[i];
    kept.push_back(t);
  }
  tracks.swap(kept);
}

void Tracker::measure_depth(const RgbdFrame& frame, const DepthSampler& depth,
                            Tracks& tracks) const {
  std::vector<cv::Point2f> px;
  px.reserve(tracks.size());
  for (const Track& t : tracks) px.push_back(t.px);
  const std::vector<cv::Point2f> undistorted = undistort_pixels(camera_, px);
  for (size_t i = 0; i < tracks.size(); ++i) {
    Track& t = tracks[i];
    t.has_depth = depth.point_at(frame, t.px, undistorted[i], &t.p_cam);
    if (t.has_depth) t.information = depth.information_at(undistorted[i], t.p_cam.z());
  }
}

}  // namespace rgbd::slam
