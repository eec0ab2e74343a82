#include "map_server/core/map_types.hpp"

namespace rgbd::map {

const char* to_string(Occupancy occupancy) {
  switch (occupancy) {
    case Occupancy::kUnknown:
      return "unknown";
    case Occupancy::kFree:
      return "free";
    case Occupancy::kOccupied:
      return "occupied";
  }
  return "?";
}

const char* to_string(RayOutcome outcome) {
  switch (outcome) {
    case RayOutcome::kHit:
      return "hit";
    case RayOutcome::kNoHit:
      return "no_hit";
    case RayOutcome::kUnknown:
      return "unknown";
  }
  return "?";
}

}  // namespace rgbd::map
