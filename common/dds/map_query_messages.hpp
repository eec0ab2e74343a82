#pragma once

// The one conversion between the map-query vocabulary (common/map_query.hpp)
// and map/request, map/reply (rgbd_map.idl). The map service decodes
// requests and encodes answers with it, the planner client the other way
// round, so a query means the same in process and over the wire. Any thread.

#include <string>

#include <Eigen/Core>

#include "common/map_query.hpp"
#include "common/result.hpp"
#include "rgbd_msg/rgbd_map.h"

namespace rgbd::dds {

rgbd_msg::Vec3 to_msg(const Eigen::Vector3d& v);
Eigen::Vector3d from_msg(const rgbd_msg::Vec3& m);

rgbd_msg::Occupancy to_msg(Occupancy occupancy);
Result<Occupancy> occupancy_from_msg(rgbd_msg::Occupancy occupancy);  // fails on an unknown value
rgbd_msg::MapFileFormat to_msg(MapFormat format);
Result<MapFormat> map_format_from_msg(rgbd_msg::MapFileFormat format);

// --- requests ----------------------------------------------------------------
// A query's request: its type and its fields; the correlation ids are the
// caller's. BoxQuery::max_centres beyond 32 bits is sent as the 32-bit
// maximum (above any server's cap, so refused alike).
rgbd_msg::MapRequest to_msg(const PointsQuery& query);
rgbd_msg::MapRequest to_msg(const RayQuery& query);
rgbd_msg::MapRequest to_msg(const BoxQuery& query);
rgbd_msg::MapRequest to_msg(const ElevationQuery& query);
rgbd_msg::MapRequest to_msg(const StepHeightQuery& query);
rgbd_msg::MapRequest map_bytes_request(MapFormat format);
rgbd_msg::MapRequest summary_request();
rgbd_msg::MapRequest save_request(const std::string& path);

// The query a request of that type asks (its type field is the caller's to
// dispatch on). Values are taken as they come: the map validates them.
void from_msg(const rgbd_msg::MapRequest& msg, PointsQuery* query);
void from_msg(const rgbd_msg::MapRequest& msg, RayQuery* query);
void from_msg(const rgbd_msg::MapRequest& msg, BoxQuery* query);
void from_msg(const rgbd_msg::MapRequest& msg, ElevationQuery* query);
void from_msg(const rgbd_msg::MapRequest& msg, StepHeightQuery* query);

// --- replies -----------------------------------------------------------------
// An answer into a reply: the version, the resolution, the frame and that
// answer's fields; type, ok, error and the correlation ids are the caller's.
void to_msg(const PointsAnswer& answer, rgbd_msg::MapReply* reply);
void to_msg(const RayAnswer& answer, rgbd_msg::MapReply* reply);
void to_msg(const BoxAnswer& answer, rgbd_msg::MapReply* reply);
void to_msg(const ElevationAnswer& answer, rgbd_msg::MapReply* reply);
void to_msg(const StepHeightAnswer& answer, rgbd_msg::MapReply* reply);
void to_msg(MapBytes answer, rgbd_msg::MapReply* reply);  // moves the bytes
void to_msg(const MapSummary& answer, rgbd_msg::MapReply* reply);
// The map's identity alone (for refusals and SAVE, which carry no answer).
void set_version(const MapVersion& version, double resolution_m, const std::string& frame_id,
                 rgbd_msg::MapReply* reply);

// The answer a reply carries; fails (with the reason) on what no map server
// sends: unknown enum values, an elevation grid whose sequences do not match
// its size, a step found without a pair compared (or the other way round).
Status from_msg(const rgbd_msg::MapReply& reply, PointsAnswer* answer);
Status from_msg(const rgbd_msg::MapReply& reply, RayAnswer* answer);
Status from_msg(const rgbd_msg::MapReply& reply, BoxAnswer* answer);
Status from_msg(const rgbd_msg::MapReply& reply, ElevationAnswer* answer);
Status from_msg(const rgbd_msg::MapReply& reply, StepHeightAnswer* answer);
Status from_msg(rgbd_msg::MapReply&& reply, MapBytes* answer);  // moves the bytes
Status from_msg(const rgbd_msg::MapReply& reply, MapSummary* answer);

}  // namespace rgbd::dds
