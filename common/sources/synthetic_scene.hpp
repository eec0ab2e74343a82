#pragma once
// The synthetic simulator lives in common/sim/ (library rgbd_sim); this header
// keeps the old include path working: the scene and its renderer, the camera
// paths, and the sensor effects.
#include "common/sim/camera_path.hpp"
#include "common/sim/sensor_effects.hpp"
#include "common/sim/synthetic_scene.hpp"
