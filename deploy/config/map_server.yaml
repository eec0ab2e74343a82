# map_server: the map core's settings. These are the built-in defaults (a
# test checks that this file and the defaults agree). Unknown keys and
# out-of-range values are rejected. Units are in the key names.

frame_id: map                  # the world frame every answer names (the keyframe poses' frame); not empty

tree:
  resolution_m: 0.05           # voxel edge, 0.01 .. 1 (the paper used 0.01; see the map benchmark for its cost)
  discretize: true             # one ray per endpoint voxel instead of per pixel (2-4x faster)

sensor:                        # keyframe depth -> point cloud
  pixel_step: 2                # every n-th pixel of every n-th row
  min_range_m: 0.1
  max_range_m: 4.0             # farther endpoints are not marked occupied
  clear_beyond_max_range: true # ... but clear free space up to max_range_m (octomap_server)
  undistort: true              # rays through the camera model's undistorted pixels
  color: false                 # keep point colours (the OcTree stores none)

sensor_model:                  # octomap_server's defaults
  prob_hit: 0.7
  prob_miss: 0.4
  clamping_min: 0.12
  clamping_max: 0.97
  occupancy_threshold: 0.5

reintegration:                 # a graph re-integrates when some keyframe moved more than
  translation_m: 0.02
  rotation_deg: 1

limits:                        # per request
  max_points: 100000
  max_ray_range_m: 20
  max_region_extent_m: 50      # box / elevation-grid edge
  max_box_centres: 100000
  max_grid_cells: 1000000

worker:                        # the integration worker
  queue_capacity: 64           # keyframes waiting for integration; a full queue makes the next one wait

autosave:                      # periodic save by the map's worker; off unless both are set
  path: ""                     # .bt (occupancy) or .ot (log-odds); path + ".state" is for --resume
  period_s: 0
  resume_wait_s: 30            # after --resume, a graph waits this long for the restored keyframes' clouds

updates:                       # map/updates for viewers: occupied leaves, deltas + periodic snapshots
  period_s: 0.5                # publish at most this often, when the map changed; 0 = off
  snapshot_every: 16           # every n-th publication is a full snapshot, 1 .. 1024
