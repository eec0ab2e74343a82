# sensor_agent: the robot-side process's settings. These are the built-in
# defaults (a test checks that this file and the defaults agree); the
# command-line options override single keys. Unknown keys and out-of-range
# values are rejected. Units are in the key names.

# openni2 (the first device) | oni:FILE | tum:DIR | recording:FILE |
# synthetic:SCENE (desk, rotation, messor_tripod95, messor_tripod45, messor_crawl)
source: synthetic:desk
camera: auto          # auto: the source's own; or a preset name, or a YAML camera file
camera_id: ""         # "" = from the source (openni2, oni:NAME, tum:FOLDER, synthetic:SCENE)
depth_codec: zstd     # lossless: png16 | zstd | rvl (zstd is the smallest and fastest on fr1)
jpeg_quality: 90      # colour JPEG, 1..100

# recorded: at the stamps' rate (a live device: as it delivers) | reliable: as
# fast as the consumer acknowledges (rgbd/frame_ack) | max: as fast as possible
# (a reliable writer blocks when full)
pace: recorded
# rgbd/frames QoS: auto = live (best effort) for an OpenNI2 device unless the
# pace is reliable, replay (reliable, nothing lost) otherwise | live | replay
qos: auto
ack_window: 4         # reliable pace: frames sent but not yet acknowledged, at most
ack_timeout_s: 10     # reliable pace: fail when no ack progress this long
match_timeout_s: 30   # replay: wait for a frame subscriber before the first frame; 0 = do not wait
finish_timeout_s: 30  # replay: wait for the readers to acknowledge every frame at the end
status_period_s: 1    # agent/status
progress_period_s: 2  # progress log line
max_frames: 0         # stop after this many frames sent; 0 = until the source ends
start_frame: 0        # skip the source's first n frames (resume a replay); the first sent has seq n
loop: false           # start the source again at its end (stamps keep rising); not for a device
record: ""            # write exactly what is sent to this recording file; "" = off
robot: ""             # robot description sent with the frames (deploy/config/robots/*.yaml); "" = the source's robot.yaml or scene, else none

dds:
  xml: ""               # "" = this checkout's deploy/dds/one_host.xml
  profile: rgbd_one_host  # rgbd_one_host (one_host.xml), rgbd_lan (lan.xml), rgbd_wifi (wifi.xml)
  domain: 0

synthetic:              # the synthetic:SCENE source
  frames: 300
  seed: 1
  noise: 0              # depth noise sigma at 1 m (metres), grows with z^2
  blur: 0               # motion blur length (pixels)

openni2:                # the openni2 and oni:FILE sources
  read_timeout_ms: 1000 # longest wait for one frame; a silent device gives a bad frame
