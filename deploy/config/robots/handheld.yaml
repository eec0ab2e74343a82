# A hand-held camera: its own base (identity mounting), no gravity from the
# mounting. With an accelerometer in the stream (TUM's accelerometer.txt, an
# OpenNI2 device that has one) the map frame's z is up; without, the map
# frame is the first camera frame.
name: handheld
frames: {map: map, base: base, camera: camera}
mounting:
  translation_m: [0.0, 0.0, 0.0]
  rotation:
    - [1.0, 0.0, 0.0]
    - [0.0, 1.0, 0.0]
    - [0.0, 0.0, 1.0]
gravity:
  from_mounting: false
  settle_s: 3.0
  max_disagreement_deg: 10
