#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "common/map_query.hpp"
#include "common/result.hpp"

namespace rgbd::planner {

// What a motion planner asks the map server, over DDS request/reply, without
// seeing DDS: the MapQuery interface (common/map_query.hpp), so that planner
// code written against MapQuery& runs on an in-process map::OccupancyMap in
// tests and on this client against the server, with the same answers. Each
// call sends one request with a fresh correlation id and waits for its reply
// up to the timeout; a refusal by the server comes back as the failure
// "map server refused the request: <the map's reason>". Every answer carries
// the map and graph versions it reflects. Thread-safe: several planner
// threads may share one client.

struct ClientOptions {
  std::string dds_xml;  // deploy/dds/*.xml
  std::string dds_profile = "rgbd_one_host";
  uint32_t domain = 0;
  std::string client_id;  // "" = host name + pid; no single quote (the reply filter quotes it)
  std::chrono::milliseconds timeout{2000};
  // Requests of this client awaiting their reply at once, over all threads
  // (> 0). One more waits for a slot, within its own timeout, and fails with
  // "too many map requests in flight" when none frees in time: a burst of
  // planner threads cannot pile up unbounded work at the server.
  size_t max_in_flight = 32;
  // Only this client's replies reach it (a content filter on map/reply that
  // the server's writer applies). false: every client's replies arrive and
  // the others' are dropped here, the old path, kept for measurements.
  bool filter_replies = true;
};

struct ClientCounters {
  uint64_t requests = 0;
  uint64_t probes =
      0;  // readiness probes of wait_for_server() (one-point queries, not in requests)
  uint64_t replies = 0;
  uint64_t timeouts = 0;
  uint64_t errors = 0;         // replies with ok == false, or that do not decode
  uint64_t stray_replies = 0;  // for this client, but nobody waits (late or unknown id)
  uint64_t mismatched = 0;     // reply of another query type than its request id asked
  // Samples the reply reader took from DDS, ours or not, and of those the
  // ones for another client (0 with filter_replies: the filter holds).
  uint64_t replies_taken = 0;
  uint64_t foreign_replies = 0;
  // Replies DDS reported lost on the way to this client (samples the
  // server's writer no longer had when this reader asked for them again).
  uint64_t replies_lost = 0;
  uint64_t in_flight = 0;           // requests (and probes) awaiting a reply now
  uint64_t max_in_flight_seen = 0;  // the most at once so far (<= max_in_flight)
  uint64_t in_flight_waits = 0;     // requests that waited for a free slot
  uint64_t in_flight_rejected = 0;  // of those, failed: no slot within the timeout (not sent)
};

class PlannerClient : public MapQuery {
 public:
  static Result<std::unique_ptr<PlannerClient>> connect(const ClientOptions& options);
  ~PlannerClient() override;
  PlannerClient(const PlannerClient&) = delete;
  PlannerClient& operator=(const PlannerClient&) = delete;

  // Waits until a map server matched both topics and answers (a one-point
  // query, repeated every 250 ms, that only `probes` counts); false on timeout.
  bool wait_for_server(std::chrono::milliseconds timeout);

  // MapQuery over DDS (the server's limits apply).
  Result<PointsAnswer> query_points(const PointsQuery& query) const override;
  Result<RayAnswer> cast_ray(const RayQuery& query) const override;
  Result<BoxAnswer> query_box(const BoxQuery& query) const override;
  Result<ElevationAnswer> elevation_grid(const ElevationQuery& query) const override;
  Result<StepHeightAnswer> step_height(const StepHeightQuery& query) const override;
  Result<MapBytes> map_bytes(MapFormat format) const override;
  Result<MapSummary> summary() const override;

  // Makes the server write its map (.bt or .ot by extension) under `name` in
  // its map dir (a file name, no folders); returns the path written on the
  // server's disk. Not a query: the in-process map saves to any path.
  Result<std::string> save(const std::string& name) const;

  const std::string& client_id() const;
  ClientCounters counters() const;
  void set_timeout(std::chrono::milliseconds timeout);

 private:
  PlannerClient();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rgbd::planner
