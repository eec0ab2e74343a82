#include "common/map_query.hpp"

namespace rgbd {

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

const char* to_string(MapFormat format) {
  switch (format) {
    case MapFormat::kBinary:
      return "binary";
    case MapFormat::kFull:
      return "full";
  }
  return "?";
}

}  // namespace rgbd
