# slam_server: the SLAM core's settings. These are the built-in defaults, one
# configuration for every sequence (TUM fr1_xyz, the synthetic scenes); a test
# checks that this file and the defaults agree. Units are in the key names.
seed: 42                       # RANSAC's generator: runs are repeatable

tracker:
  orb_features: 1000           # strongest ORB keypoints detected per keyframe
  orb_scale_factor: 1.2
  orb_levels: 8
  orb_fast_threshold: 20
  lk_window_px: 15             # Lucas-Kanade window (odd)
  lk_levels: 3                 # pyramid levels above the image
  lk_iterations: 30
  lk_epsilon: 0.01
  max_forward_backward_px: 0   # > 0: forward-backward check (doubles the LK cost)
  min_tracks: 150              # fewer surviving tracks force a keyframe (re-detection)
  target_tracks: 400           # a keyframe tops the tracks up to this many
  min_keypoint_distance_px: 3  # new keypoints keep this far from existing tracks
  image_border_px: 8

depth:
  min_m: 0.1
  max_m: 6.0
  max_edge_jump: 0.03          # relative jump in the 3x3 neighbourhood: a depth edge, skipped
  compensate_time_offset: true # move depth to the colour time (Kinect streams are not synchronous)

ransac:                        # preemptive RANSAC, 3-point Umeyama hypotheses
  hypotheses: 487              # ln(0.02) / ln(1 - 0.2^3)
  block_size: 32
  inlier_distance_m: 0.04
  min_inlier_ratio: 0.2
  min_inliers: 15
  refine_rounds: 2

refinement:                    # per-frame pose against the feature map
  max_iterations: 8
  huber_threshold: 2.5         # whitened residual norm
  outlier_chi2: 16
  min_matches: 12
  min_inlier_share: 0           # of the candidates, kept as inliers (0: any)
  # A blurred frame's tracks can slide together into a consensus that is not
  # the motion; a refinement that keeps fewer than this share of them fails
  # (the frame is VO-only). On every 3rd frame of fr1_xyz 0-499 (threaded):
  # ATE 12.5-20.4 -> 12.6-13.4 mm; windows unchanged within their spread.
  blurred_min_inlier_share: 0.3

matching:                      # guided matching of map features on keyframes
  search_radius_px: 12
  search_sphere_m: 0.12
  max_hamming: 64
  ratio: 0.85
  octave_tolerance: 1
  max_depth_m: 5.0

dense:                         # per-frame pose refined against the reference keyframe's pixels
  # Photometric + geometric Gauss-Newton on an image pyramid, robust scales
  # estimated from each step's residuals; started from the feature pose. Its
  # pose is a prior of the map refinement, and a new keyframe's dense pose an
  # edge to the previous keyframe. Chosen on fr1_xyz frames 0-499 (windows
  # 0-199, 150-349, 300-499; tests/benchmarks/accuracy_protocol.py),
  # sequential back-end: ATE 11.9 -> 11.0 mm, RPE per frame 0.432 -> 0.397 deg
  # and 6.62 -> 5.81 mm; a replacement of the feature pose, or the geometric
  # term alone, was worse.
  enabled: true
  finest_level: 1              # 0: full resolution, 1: half
  levels: 3
  max_iterations: 10           # Gauss-Newton steps per level
  min_gradient: 8              # grey levels per pixel of a reference pixel
  max_points: 4000             # reference pixels per level
  geometric: true              # the depth residual beside the photometric one
  max_depth_m: 4.0
  min_valid_share: 0.3         # of the reference pixels, visible with valid data
  max_correction_m: 0.03       # a larger move from the feature pose is refused
  max_correction_deg: 2.0
  information_scale: 1.0       # > 0: a prior of the map refinement (information times this); 0: replaces it
  keyframe_edge_scale: 1.0     # > 0: a new keyframe's dense pose is also a graph edge (information times this)
  keyframe_edge_max_disagreement_m: 0.01    # ... made only when dense and feature pose agree this well
  keyframe_edge_max_disagreement_deg: 0.3

keyframes:
  min_covisibility: 0.7        # share of the last keyframe's features still tracked
  max_translation_m: 0.1
  max_rotation_deg: 8
  max_frames_between: 15
  reuse_on_revisit: true       # a frame back where a keyframe is attaches to it (no new keyframe)
  revisit_max_translation_m: 0.05
  revisit_max_rotation_deg: 5
  revisit_min_covisibility: 0.6  # of the revisited keyframe's features, after guided matching

keyframe_builder:
  max_new_features: 500
  pose_edge_below_measurements: 80  # add a VO pose edge when fewer features are re-observed
  min_new_feature_distance_m: 0.01

relocalization:                # lost: ORB descriptors against the whole map, RANSAC, no pose guess
  enabled: true
  max_hamming: 50
  ratio: 0.8
  hypotheses: 2000
  min_inliers: 20
  inlier_distance_m: 0.04
  # A sharp frame that VO tracks but the map holds by fewer features than
  # this has likely inherited a wrong pose from a blurred one: it is searched
  # for in the whole map too, and moved when that holds twice the features.
  reanchor_below_map_matches: 40

blur_gating:                   # blurred frames (walking robot's vibration) are tracked, never keyframes
  enabled: true
  min_relative_sharpness: 0.5  # blurred: below this share of the sharpest of the last window_frames
  window_frames: 30
  max_deferred_frames: 30      # a keyframe waits at most this many frames for a sharp one

loop_closure:                  # by appearance: bag of binary words over ORB, RANSAC, loop edge
  enabled: true
  threaded: true               # in its own thread, fed with new keyframes (false: inside the keyframe's frame)
  vocabulary_words: 500        # trained online on the first keyframes' descriptors
  training_keyframes: 10
  min_keyframe_gap: 20         # candidates at least this many keyframes older
  min_score: 0.05              # bag-of-words similarity
  candidates: 3                # verified, best first
  max_covisibility: 0.3        # a candidate already tracked this much is connected, not a loop
  max_hamming: 50              # verification: descriptors against the candidate's features, RANSAC
  ratio: 0.8
  hypotheses: 1000
  min_inliers: 40
  inlier_distance_m: 0.04

backend:
  threaded: true               # solve in the back-end thread (false: inside the front-end call)
  final_iterations: 100
  depth_noise:
    # Weight of a point measurement. The pixel term is Lucas-Kanade's precision;
    # the depth term is the effective depth uncertainty, larger than the
    # Kinect's random noise (1.4 mm at 1 m) because its errors are structured
    # (registration, quantisation, timing): trusting depth less than pixels is
    # what gave the best poses on real data.
    depth_sigma_at_1m: 0.02
    pixel_sigma: 1.0
  optimizer:
    max_iterations: 20
    robust_loss_scale: 2.0     # Cauchy delta on whitened residuals
    robust_pose_constraints: true
    num_threads: 1             # reader and front-end keep both cores busy; a second solver thread was slower
    linear_solver: sparse_schur
    dense_schur_max_keyframes: 150  # up to this many keyframes the reduced system is solved densely (same step, faster)
    max_solver_time_s: 10.0
    function_tolerance: 1.0e-6
