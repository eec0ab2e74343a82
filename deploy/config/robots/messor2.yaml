# The walking robot of the paper (Messor II hexapod): the Xtion 0.40 m above
# the ground on the base's vertical axis (a 0.25 m mast on the trunk), looking
# ahead tilted down 20 deg. Frames: base x forward, y left, z up, origin on
# the ground under the trunk; camera optical (x right, y down, z ahead).
name: messor2
frames: {map: map, base: base, camera: camera}
mounting:                      # T_base_camera
  translation_m: [0.0, 0.0, 0.40]
  rotation:                    # rows; columns are the camera's axes in the base frame
    - [0.0, -0.342020143, 0.939692621]
    - [-1.0, 0.0, 0.0]
    - [0.0, -0.939692621, -0.342020143]
gravity:
  from_mounting: true          # the trunk is level on average while the frame settles
  settle_s: 3.0                # a few gait cycles: the trunk's pitch and roll average out
  max_disagreement_deg: 10     # an accelerometer further from the mounting's up is refused
