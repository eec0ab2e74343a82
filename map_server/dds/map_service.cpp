#include "map_server/dds/map_service.hpp"

#include <filesystem>
#include <string>
#include <utility>

#include "common/dds/map_query_messages.hpp"

namespace rgbd::map {

namespace {

// A file name without folders, so that it stays inside map_dir.
Result<std::string> save_target(const SaveRules& rules, const std::string& name) {
  using R = Result<std::string>;
  if (rules.map_dir.empty()) return R::failure("this server does not save on request (no map dir)");
  const std::filesystem::path p(name);
  if (name.empty() || p.has_parent_path() || p.is_absolute() || name == "." || name == "..") {
    return R::failure("save takes a file name inside the server's map dir, not a path: '" + name +
                      "'");
  }
  const std::string ext = p.extension().string();
  if (ext != ".bt" && ext != ".ot") return R::failure("save needs a .bt or .ot file name");
  return (std::filesystem::path(rules.map_dir) / p).string();
}

template <typename T>
bool fail_if(const Result<T>& r, rgbd_msg::MapReply* reply) {
  if (r) return false;
  reply->ok(false);
  reply->error(r.error());
  return true;
}

// Decodes the request as a Query, asks the map, encodes the answer or the
// refusal: the one path of every query the map answers.
template <typename Query, typename Ask>
void answer(const rgbd_msg::MapRequest& request, rgbd_msg::MapReply* reply, Ask&& ask) {
  Query query;
  dds::from_msg(request, &query);
  auto a = ask(query);
  if (fail_if(a, reply)) return;
  dds::to_msg(*a, reply);
}

// A reply to `request` with its correlation ids, ok, and the map's version
// (refusals carry it too).
rgbd_msg::MapReply reply_to(const OccupancyMap& map, const rgbd_msg::MapRequest& request) {
  rgbd_msg::MapReply reply;
  reply.client_id(request.client_id());
  reply.request_id(request.request_id());
  reply.type(request.type());
  reply.ok(true);
  dds::set_version(map.version(), map.config().tree.resolution_m, map.config().frame_id, &reply);
  return reply;
}

}  // namespace

const char* query_name(rgbd_msg::MapQueryType type) {
  switch (type) {
    case rgbd_msg::MAP_QUERY_POINTS:
      return "points";
    case rgbd_msg::MAP_QUERY_RAY:
      return "ray";
    case rgbd_msg::MAP_QUERY_BOX:
      return "box";
    case rgbd_msg::MAP_QUERY_ELEVATION:
      return "elevation";
    case rgbd_msg::MAP_QUERY_FULL_MAP:
      return "full_map";
    case rgbd_msg::MAP_QUERY_STATS:
      return "stats";
    case rgbd_msg::MAP_QUERY_SAVE:
      return "save";
    case rgbd_msg::MAP_QUERY_STEP_HEIGHT:
      return "step_height";
  }
  return "unknown";
}

bool is_quick_request(const rgbd_msg::MapRequest& request) {
  switch (request.type()) {
    case rgbd_msg::MAP_QUERY_POINTS:
      return request.points().size() <= kQuickPoints;
    case rgbd_msg::MAP_QUERY_RAY:
      return true;
    default:
      return false;
  }
}

rgbd_msg::MapReply refuse_request(const OccupancyMap& map, const rgbd_msg::MapRequest& request,
                                  const std::string& reason, const std::string& counted_as,
                                  ServiceCounters* counters) {
  rgbd_msg::MapReply reply = reply_to(map, request);
  reply.ok(false);
  reply.error(reason);
  if (counters) {
    ++counters->requests;
    ++counters->refused[counted_as];
  }
  return reply;
}

rgbd_msg::MapReply answer_request(const OccupancyMap& map, const rgbd_msg::MapRequest& request,
                                  const SaveRules& save_rules, ServiceCounters* counters) {
  rgbd_msg::MapReply reply = reply_to(map, request);
  if (counters) ++counters->requests;

  switch (request.type()) {
    case rgbd_msg::MAP_QUERY_POINTS:
      answer<PointsQuery>(request, &reply, [&](const auto& q) { return map.query_points(q); });
      break;
    case rgbd_msg::MAP_QUERY_RAY:
      answer<RayQuery>(request, &reply, [&](const auto& q) { return map.cast_ray(q); });
      break;
    case rgbd_msg::MAP_QUERY_BOX:
      answer<BoxQuery>(request, &reply, [&](const auto& q) { return map.query_box(q); });
      break;
    case rgbd_msg::MAP_QUERY_ELEVATION:
      answer<ElevationQuery>(request, &reply, [&](const auto& q) { return map.elevation_grid(q); });
      break;
    case rgbd_msg::MAP_QUERY_STEP_HEIGHT:
      answer<StepHeightQuery>(request, &reply, [&](const auto& q) { return map.step_height(q); });
      break;
    case rgbd_msg::MAP_QUERY_FULL_MAP: {
      auto format = dds::map_format_from_msg(request.format());
      if (fail_if(format, &reply)) break;
      auto a = map.map_bytes(*format);
      if (fail_if(a, &reply)) break;
      dds::to_msg(std::move(*a), &reply);
      break;
    }
    case rgbd_msg::MAP_QUERY_STATS: {
      auto a = map.summary();
      if (fail_if(a, &reply)) break;
      dds::to_msg(*a, &reply);
      break;
    }
    case rgbd_msg::MAP_QUERY_SAVE: {
      auto target = save_target(save_rules, request.path());
      if (fail_if(target, &reply)) break;
      const MapVersion before = map.version();
      if (Status saved = map.save(*target); !saved) {
        reply.ok(false);
        reply.error(saved.error());
        break;
      }
      dds::set_version(before, map.config().tree.resolution_m, map.config().frame_id, &reply);
      reply.saved_path(*target);
      break;
    }
    default:
      reply.ok(false);
      reply.error("unknown request type " + std::to_string(static_cast<int>(request.type())));
      break;
  }
  if (counters) {
    if (reply.ok()) {
      ++counters->answered;
    } else {
      ++counters->refused[query_name(request.type())];
    }
  }
  return reply;
}

}  // namespace rgbd::map
