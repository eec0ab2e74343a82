#pragma once

#include "common/map_update.hpp"
#include "common/result.hpp"
#include "rgbd_msg/rgbd_map.h"

namespace rgbd::dds {

// ToMsg/FromMsg of map/updates. from_msg fails on an unknown kind and on
// whatever validate(MapUpdateRecord) refuses, so a receiver only ever sees
// well-formed updates. Any thread.

rgbd_msg::MapUpdate to_msg(const MapUpdateRecord& update);
Result<MapUpdateRecord> from_msg(const rgbd_msg::MapUpdate& msg);

}  // namespace rgbd::dds
