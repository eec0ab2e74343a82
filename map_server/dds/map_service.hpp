#pragma once

#include <cstdint>
#include <map>
#include <string>

#include "map_server/core/occupancy_map.hpp"
#include "rgbd_msg/rgbd_map.h"

namespace rgbd::map {

// Where SAVE requests may write: file names only, inside this folder, so a
// remote client cannot make the server write anywhere else on its disk.
struct SaveRules {
  std::string map_dir;  // "" = SAVE refused
};

struct ServiceCounters {
  uint64_t requests = 0;
  uint64_t answered = 0;
  std::map<std::string, uint64_t> refused;  // by request type, e.g. "box"
};

// Answers one planner request from the map: the DDS-free heart of the map
// service (the node only moves samples). The request is decoded into the
// shared query types and the answer encoded by the one conversion
// (common/dds/map_query_messages.hpp), and the map answers through its
// MapQuery calls, so a query over the wire gets the in-process answer.
// Never throws; anything wrong with the request (NaN, inverted or huge
// regions, unknown type or format, a SAVE path outside map_dir) gives
// ok == false with the map's reason. The reply carries the request's
// correlation ids and the map and graph versions it reflects.
rgbd_msg::MapReply answer_request(const OccupancyMap& map, const rgbd_msg::MapRequest& request,
                                  const SaveRules& save_rules, ServiceCounters* counters);

const char* query_name(rgbd_msg::MapQueryType type);

// The refusal of `request` with `reason` (ok == false, the correlation ids
// and the map's version), counted in `counters` under `counted_as`; for
// requests the node cannot take (its queue is full).
rgbd_msg::MapReply refuse_request(const OccupancyMap& map, const rgbd_msg::MapRequest& request,
                                  const std::string& reason, const std::string& counted_as,
                                  ServiceCounters* counters);

// Whether answering `request` costs so little (a point batch of at most
// kQuickPoints, one ray of the map's bounded range) that the node answers it
// in the DDS thread that delivered it, saving the hand-over to its request
// thread: on this 2-core VM a thread wake-up costs more than such an answer.
// Boxes, grids, whole maps and saves take their own thread.
inline constexpr size_t kQuickPoints = 256;
bool is_quick_request(const rgbd_msg::MapRequest& request);

}  // namespace rgbd::map
