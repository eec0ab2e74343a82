#pragma once
// The synthetic frame source lives in common/sim/ (library rgbd_sim); this
// header keeps the old include path working.
#include "common/sim/synthetic_source.hpp"
