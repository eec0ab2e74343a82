# rgbd_sim: the synthetic RGB-D simulator: the textured-box worlds (scene
# set-up), the ray-casting renderer (culling, shading), the camera paths and
# the walking robot's gait, the sensor effects (depth noise, motion and gait
# blur), and SyntheticSource, the FrameSource over them. Linked by what
# renders synthetic scenes: synth_rgbd, the agent (synthetic:SCENE), the SLAM
# server's synthetic offline mode, and the tests.
add_library(rgbd_sim
  camera_path.cpp
  culling.cpp
  gait_blur.cpp
  motion_blur.cpp
  procedural_texture.cpp
  render.cpp
  scene_catalogue.cpp
  sensor_effects.cpp
  synthetic_source.cpp
  walking_gait.cpp
)
target_link_libraries(rgbd_sim PUBLIC rgbd_sources rgbd_common PRIVATE opencv_imgproc)
rgbd_set_warnings(rgbd_sim)

# synth_rgbd: renders a synthetic scene into a TUM folder.
add_executable(synth_rgbd synth_rgbd_main.cpp)
target_link_libraries(synth_rgbd PRIVATE rgbd_sim rgbd_sources CLI11::CLI11)
rgbd_set_warnings(synth_rgbd)
