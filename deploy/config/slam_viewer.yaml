# slam_viewer: the live web view. These are the built-in defaults (a test
# checks that this file and the defaults agree). Unknown keys and
# out-of-range values are rejected. Units are in the key names.

name: slam_viewer              # shown in the page; tells several viewers apart

http:
  bind_address: 127.0.0.1      # 0.0.0.0 serves other machines (no authentication: a trusted LAN only)
  port: 8080                   # 0 = any free port (the log says which)
  web_root: ""                 # "" = the repository's clients/viewer/web

dds:
  xml: ""                      # "" = the repository's deploy/dds/one_host.xml
  profile: rgbd_one_host
  domain: 0
  keyframe_history: 4096       # as the SLAM server keeps
  batch_ms: 40                 # takes what DDS delivered at most this often: one wake-up per batch

cloud:                         # keyframe depth -> the clouds browsers draw (from slam/keyframe_previews)
  pixel_step: 8                # every n-th pixel of every n-th row (80x60 points at VGA); a multiple of
                               # the SLAM server's --preview-step (4), else rounded up to one
  max_range_m: 4

browsers:
  max_queue_mb: 16             # a browser this far behind gets a fresh snapshot instead
  counters_period_s: 1
  max_poses: 200000            # trajectory kept for browsers that join late (~2 h at 30 Hz)

foxglove:                      # the Foxglove WebSocket protocol, on the HTTP port (PROTOCOL.md)
  enabled: true
  path: /foxglove              # Foxglove / Lichtblick: open ws://127.0.0.1:8080/foxglove
  max_queue_mb: 16             # a client this far behind is dropped to the latest state
  flush_period_s: 0.5          # trajectory and voxel messages, at most this often
