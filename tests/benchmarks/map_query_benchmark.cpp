// map_query_benchmark: point-query round trips over DDS to a real map_server
// process, with 1 and with 8 planner clients querying at once. It first
// builds the map the way a user does: sensor_agent replays fr1_xyz to
// slam_server --dds, which feeds map_server; then the planners ask.
// CPU per reply: of this process (every client) and of map_server. Then the
// same point checks on a planner's local occupancy mirror of map/updates
// (no request crosses the wire).
//   build/benchmarks/map_query_benchmark [--queries N] [--points P] [--clients "1 8"]
//                                        [--reply-filter on|off]

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "clients/planner/occupancy_mirror.hpp"
#include "clients/planner/planner_client.hpp"
#include "tests/benchmarks/bench_util.hpp"
#include "tests/process_util.hpp"

namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

const std::string kBin = RGBD_BIN_DIR;
const std::string kXml = std::string(RGBD_SOURCE_DIR) + "/deploy/dds/one_host.xml";

using rgbd::bench::percentile;

struct ClientRun {
  std::vector<double> ms;
  uint64_t errors = 0;
  uint64_t wrong = 0;  // answers not matching the request (size, correlation)
};

}  // namespace

int main(int argc, char** argv) {
  int queries = 2000;
  int points = 1;
  std::vector<int> client_counts = {1, 8};
  uint32_t domain = 232;
  std::string dataset = std::string(RGBD_SOURCE_DIR) + "/../shared/data/rgbd_dataset_freiburg1_xyz";
  std::string map_file;
  std::string reply_filter = "on";
  CLI::App app{"map_query_benchmark: point-query round trips to map_server over DDS"};
  app.add_option("--queries", queries, "queries per client")->capture_default_str();
  app.add_option("--points", points, "points per query")->capture_default_str();
  app.add_option("--clients", client_counts, "client counts to run")->capture_default_str();
  app.add_option("--domain", domain, "DDS domain id")->capture_default_str();
  app.add_option("--dataset", dataset, "TUM folder the map is built from")->capture_default_str();
  app.add_option("--map", map_file, "serve this .bt/.ot map instead of building one");
  app.add_option("--reply-filter", reply_filter,
                 "on: each client gets only its replies; off: every client's (the old path)")
      ->check(CLI::IsMember({"on", "off"}))
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  const fs::path dir = fs::temp_directory_path() / ("map_query_bench_" + std::to_string(getpid()));
  fs::create_directories(dir);
  const std::string d = std::to_string(domain);
  std::vector<std::string> mapper_args = {
      kBin + "/map_server",     "--domain", d, "--dds-xml", kXml, "--map-out",
      (dir / "map.bt").string()};
  if (!map_file.empty()) {
    mapper_args.push_back("--load");
    mapper_args.push_back(map_file);
  }
  rgbd::test::ChildProcess mapper(mapper_args, (dir / "map.log").string());
  if (map_file.empty()) {
    rgbd::test::ChildProcess server({kBin + "/slam_server", "--dds", "--domain", d, "--dds-xml",
                                     kXml, "--trajectory", (dir / "trajectory.txt").string()},
                                    (dir / "server.log").string());
    rgbd::test::ChildProcess agent({kBin + "/sensor_agent", "--source", "tum:" + dataset, "--pace",
                                    "reliable", "--domain", d, "--dds-xml", kXml},
                                   (dir / "agent.log").string());
    if (agent.wait(600s) != 0 || server.wait(120s) != 0) {
      std::fprintf(stderr, "map_query_benchmark: the mapping run failed:\n%s\n%s\n",
                   agent.output().c_str(), server.output().c_str());
      return 1;
    }
  }
  rgbd::planner::ClientOptions options;
  options.dds_xml = kXml;
  options.domain = domain;
  options.timeout = 2s;
  options.filter_replies = reply_filter == "on";
  auto probe = rgbd::planner::PlannerClient::connect(options);
  if (!probe || !(*probe)->wait_for_server(30s)) {
    std::fprintf(stderr, "map_query_benchmark: no map server\n");
    return 1;
  }
  auto stats = (*probe)->summary();
  for (int i = 0; i < 200 && map_file.empty() && stats && stats->version.graph_version == 0; ++i) {
    std::this_thread::sleep_for(100ms);
    stats = (*probe)->summary();
  }
  if (!stats) {
    std::fprintf(stderr, "map_query_benchmark: %s\n", stats.error().c_str());
    return 1;
  }
  std::printf(
      "map after fr1_xyz: %llu keyframes, %llu nodes, %.1f MB (tree + kept clouds), "
      "map version %llu, graph version %llu, resolution %.3f m\n",
      static_cast<unsigned long long>(stats->keyframes),
      static_cast<unsigned long long>(stats->tree_nodes), stats->memory_bytes / 1e6,
      static_cast<unsigned long long>(stats->version.map_version),
      static_cast<unsigned long long>(stats->version.graph_version), stats->resolution_m);
  std::printf(
      "%d queries per client, %d point(s) per query, in the map's box around the scene, "
      "reply filter %s\n",
      queries, points, reply_filter.c_str());
  std::printf("%8s %9s %9s %9s %9s %9s %10s %7s %7s %7s %12s %12s %10s\n", "clients", "p50 ms",
              "p90 ms", "p99 ms", "max ms", "mean ms", "queries/s", "errors", "lost", "wrong",
              "client us/q", "server us/q", "taken/q");

  for (int count : client_counts) {
    std::vector<std::unique_ptr<rgbd::planner::PlannerClient>> clients;
    for (int c = 0; c < count; ++c) {
      options.client_id = "bench-" + std::to_string(c);
      auto client = rgbd::planner::PlannerClient::connect(options);
      if (!client || !(*client)->wait_for_server(30s)) {
        std::fprintf(stderr, "map_query_benchmark: client %d did not connect\n", c);
        return 1;
      }
      clients.push_back(std::move(*client));
    }
    std::vector<ClientRun> runs(static_cast<size_t>(count));
    std::vector<std::thread> threads;
    uint64_t taken_before = 0;
    for (const auto& client : clients) taken_before += client->counters().replies_taken;
    const double client_cpu0 = rgbd::bench::cpu_seconds(::getpid());
    const double server_cpu0 = rgbd::bench::cpu_seconds(mapper.pid());
    const auto start = Clock::now();
    for (int c = 0; c < count; ++c) {
      threads.emplace_back([&, c] {
        std::mt19937 rng(static_cast<uint32_t>(c + 1));
        std::uniform_real_distribution<double> xy(-1.0, 1.0), z(0.0, 2.5);
        ClientRun& run = runs[static_cast<size_t>(c)];
        run.ms.reserve(static_cast<size_t>(queries));
        for (int q = 0; q < queries; ++q) {
          rgbd::PointsQuery query;
          std::vector<Eigen::Vector3d>& batch = query.points;
          for (int p = 0; p < points; ++p) batch.emplace_back(xy(rng), xy(rng), z(rng));
          const auto t0 = Clock::now();
          auto answer = clients[static_cast<size_t>(c)]->query_points(query);
          run.ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
          if (!answer) {
            if (run.errors++ < 3)
              std::fprintf(stderr, "client %d: %s\n", c, answer.error().c_str());
          } else if (answer->points.size() != batch.size()) {
            ++run.wrong;
          }
        }
      });
    }
    for (auto& t : threads) t.join();
    const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
    const double client_cpu = rgbd::bench::cpu_seconds(::getpid()) - client_cpu0;
    const double server_cpu = rgbd::bench::cpu_seconds(mapper.pid()) - server_cpu0;
    uint64_t taken = 0;
    uint64_t dds_lost = 0;  // replies DDS reported lost on the way (a timeout each)
    for (const auto& client : clients) {
      taken += client->counters().replies_taken;
      dds_lost += client->counters().replies_lost;
    }
    taken -= taken_before;
    std::vector<double> all;
    uint64_t errors = 0, wrong = 0;
    double sum = 0.0;
    for (const auto& r : runs) {
      all.insert(all.end(), r.ms.begin(), r.ms.end());
      errors += r.errors;
      wrong += r.wrong;
    }
    for (double v : all) sum += v;
    const double n = static_cast<double>(all.size());
    std::printf("%8d %9.3f %9.3f %9.3f %9.3f %9.3f %10.0f %7llu %7llu %7llu %12.1f %12.1f %10.2f\n",
                count, percentile(all, 0.50), percentile(all, 0.90), percentile(all, 0.99),
                percentile(all, 1.0), sum / n, n / seconds, static_cast<unsigned long long>(errors),
                static_cast<unsigned long long>(dds_lost), static_cast<unsigned long long>(wrong),
                1e6 * client_cpu / n, 1e6 * server_cpu / n, static_cast<double>(taken) / n);
  }
  auto mirror = rgbd::planner::OccupancyMirror::connect(options);
  if (!mirror || !(*mirror)->wait_for_version(stats->version.map_version, 60s)) {
    std::fprintf(stderr, "map_query_benchmark: the occupancy mirror got no map/updates\n");
    return 1;
  }
  {
    std::mt19937 rng(99);
    std::uniform_real_distribution<double> xy(-1.0, 1.0), z(0.0, 2.5);
    std::vector<Eigen::Vector3d> batch(64);
    const int batches = 20000;
    size_t occupied = 0;
    const double cpu0 = rgbd::bench::cpu_seconds(::getpid());
    const auto t0 = Clock::now();
    for (int b = 0; b < batches; ++b) {
      for (auto& p : batch) p = {xy(rng), xy(rng), z(rng)};
      auto answer = (*mirror)->occupied(batch);
      if (!answer) {
        std::fprintf(stderr, "map_query_benchmark: mirror: %s\n", answer.error().c_str());
        return 1;
      }
      for (uint8_t o : answer->occupied) occupied += o;
    }
    const double s = std::chrono::duration<double>(Clock::now() - t0).count();
    const double cpu = rgbd::bench::cpu_seconds(::getpid()) - cpu0;
    const double checks = 64.0 * batches;
    std::printf(
        "local occupancy mirror (map version %llu, %zu occupied leaves): %.0f point checks/s in "
        "batches of 64, %.3f us CPU per check, %zu of %.0f occupied\n",
        static_cast<unsigned long long>((*mirror)->version().map_version),
        (*mirror)->occupied_leaves(), checks / s, 1e6 * cpu / checks, occupied, checks);
  }
  mapper.signal(SIGTERM);
  mapper.wait(120s);
  if (std::getenv("RGBD_KEEP_LOGS") == nullptr) fs::remove_all(dir);
  if (std::system("fastdds shm clean >/dev/null 2>&1") != 0) std::fprintf(stderr, "shm clean\n");
  return 0;
}
