// planner_worker: one planner process for the load and soak benchmarks, with
// --clients planner clients (each its own PlannerClient, participant and
// thread; ids ID-0, ID-1, ... when more than one). Each asks the map server a
// mix of questions (points, ray, box, elevation) as fast as the replies come
// (or at --rate queries/s, on a fixed schedule; latency is measured from the
// send), checks that every answer fits its question; the process writes the
// latencies and counters of all its clients to --out for the parent.
// A wrong answer is one whose shape does not fit the request (point count,
// box voxel total, grid size, ray geometry) or whose map or graph version is
// older than one this client already saw; a lost one is a timeout.
//   planner_worker --domain D --dds-xml X --client-id ID --duration S --out FILE
//                  [--start-at UNIX_MS] [--rate Q] [--clients N] [--mix points,ray,box,elevation]
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "clients/planner/planner_client.hpp"

namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using rgbd::MapVersion;

struct Outcome {
  bool answered = false;  // a reply came (ok or refused)
  bool timeout = false;
  std::string wrong;  // why the answer does not fit its request
  MapVersion version;
};

// The voxel total of a box whose corners lie on voxel centres, so that the
// key range is exact whatever the rounding of the coordinates.
uint64_t box_voxels(const Eigen::Vector3d& min, const Eigen::Vector3d& max, double res) {
  uint64_t n = 1;
  for (int a = 0; a < 3; ++a)
    n *= static_cast<uint64_t>(std::llround(std::floor(max[a] / res) - std::floor(min[a] / res))) +
         1;
  return n;
}

class Asker {
 public:
  Asker(rgbd::planner::PlannerClient& client, uint32_t seed, int points)
      : client_(client), rng_(seed), points_(points) {}

  // The tree's resolution, for placing boxes on voxel centres.
  void set_resolution(double r) { res_ = r; }

  Outcome points() {
    std::uniform_real_distribution<double> xy(-1.5, 1.5), z(0.0, 3.0);
    rgbd::PointsQuery q;
    std::vector<Eigen::Vector3d>& batch = q.points;
    for (int i = 0; i < points_; ++i) batch.emplace_back(xy(rng_), xy(rng_), z(rng_));
    auto a = client_.query_points(q);
    Outcome o = settle(a);
    if (!a) return o;
    if (a->points.size() != batch.size()) {
      o.wrong = std::to_string(a->points.size()) + " points for " + std::to_string(batch.size());
    }
    for (const auto& p : a->points) {
      if (!(p.probability >= 0.0f && p.probability <= 1.0f)) o.wrong = "probability out of [0, 1]";
    }
    return o;
  }

  Outcome ray() {
    std::uniform_real_distribution<double> d(-0.6, 0.6);
    rgbd::RayQuery q;
    q.origin = Eigen::Vector3d(0.0, 0.0, 0.0);
    q.direction = Eigen::Vector3d(d(rng_), d(rng_), 1.0);
    q.max_range_m = 4.0;
    const double range = q.max_range_m;
    auto a = client_.cast_ray(q);
    Outcome o = settle(a);
    if (!a) return o;
    const double tol = 2.0 * a->resolution_m + 1e-6;
    if (!std::isfinite(a->distance_m) || a->distance_m < 0.0 || a->distance_m > range + tol) {
      o.wrong = "ray distance " + std::to_string(a->distance_m);
    } else if (std::abs((a->end - q.origin).norm() - a->distance_m) > 1e-3) {
      o.wrong = "ray end not at its distance";
    }
    return o;
  }

  Outcome box() {
    std::uniform_int_distribution<int> cx(-100, 100), cz(20, 250), half(5, 20);
    const double r = res_;
    const Eigen::Vector3d centre(cx(rng_) * 0.01, cx(rng_) * 0.01, cz(rng_) * 0.01);
    const int h = half(rng_);
    // Corners on voxel centres: (k + 0.5) * resolution.
    auto on_grid = [r](double v) { return (std::floor(v / r) + 0.5) * r; };
    Eigen::Vector3d min, max;
    for (int k = 0; k < 3; ++k) {
      min[k] = on_grid(centre[k] - h * 0.01);
      max[k] = on_grid(centre[k] + h * 0.01);
    }
    const uint32_t cap = 2000;
    rgbd::BoxQuery q;
    q.min = min;
    q.max = max;
    q.want_occupied_centres = true;
    q.max_centres = cap;
    auto a = client_.query_box(q);
    Outcome o = settle(a);
    if (!a) return o;
    const uint64_t total = box_voxels(min, max, a->resolution_m);
    if (a->occupied + a->free + a->unknown != total) {
      o.wrong = "box counts " + std::to_string(a->occupied + a->free + a->unknown) + " for " +
                std::to_string(total) + " voxels";
    } else if (a->occupied_centres.size() > cap ||
               (!a->centres_truncated && a->occupied_centres.size() != a->occupied)) {
      o.wrong = "box: " + std::to_string(a->occupied_centres.size()) + " centres for " +
                std::to_string(a->occupied) + " occupied";
    }
    return o;
  }

  Outcome elevation() {
    std::uniform_int_distribution<int> c(-10, 10);
    const double cell = 0.05;
    const Eigen::Vector3d min(c(rng_) * 0.1 - 0.5, c(rng_) * 0.1 - 0.5, 0.0);
    const Eigen::Vector3d max = min + Eigen::Vector3d(1.0, 1.0, 3.0);
    rgbd::ElevationQuery q;
    q.min_xy = min.head<2>();
    q.max_xy = max.head<2>();
    q.z_min = min.z();
    q.z_max = max.z();
    q.cell_size_m = cell;
    auto a = client_.elevation_grid(q);
    Outcome o = settle(a);
    if (!a) return o;
    // origin_xy is the centre of cell (0, 0).
    if (a->cols != 20 || a->rows != 20 || a->cells.size() != 400 ||
        std::abs(a->cell_size_m - cell) > 1e-9 ||
        std::abs(a->origin_xy.x() - (min.x() + cell / 2)) > 1e-6) {
      o.wrong =
          "grid " + std::to_string(a->cols) + " x " + std::to_string(a->rows) + " for 20 x 20";
    }
    return o;
  }

 private:
  template <typename T>
  Outcome settle(const rgbd::Result<T>& a) {
    Outcome o;
    if (a) {
      o.answered = true;
      const MapVersion& v = a->version;
      o.version = v;
      // Each call waits for its reply, so later answers may not be older.
      if (v.map_version < last_.map_version || v.graph_version < last_.graph_version) {
        o.wrong = "version went back: map " + std::to_string(last_.map_version) + " -> " +
                  std::to_string(v.map_version) + ", graph " + std::to_string(last_.graph_version) +
                  " -> " + std::to_string(v.graph_version);
      }
      last_.map_version = std::max(last_.map_version, v.map_version);
      last_.graph_version = std::max(last_.graph_version, v.graph_version);
      return o;
    }
    const bool timed_out = a.error().find("no reply") != std::string::npos;
    o.timeout = timed_out;
    o.answered = !timed_out && a.error().find("refused") != std::string::npos;
    if (!timed_out) o.wrong = a.error();
    return o;
  }

  rgbd::planner::PlannerClient& client_;
  std::mt19937 rng_;
  int points_;
  double res_ = 0.01;
  MapVersion last_;
};

struct Settings {
  double duration_s = 60.0;
  double rate = 0.0;
  int64_t start_at_ms = 0;
  int points = 16;
  int timeout_ms = 5000;
  std::vector<std::string> types;
};

struct ClientResult {
  bool connected = false;
  std::map<std::string, std::vector<double>> latency_ms;
  std::map<std::string, uint64_t> counters;
};

// One planner client's whole run: connect, wait for the common start, ask.
ClientResult run_client(rgbd::planner::ClientOptions options, uint32_t seed, const Settings& set) {
  ClientResult r;
  options.timeout = std::chrono::milliseconds(set.timeout_ms);
  auto client = rgbd::planner::PlannerClient::connect(options);
  if (!client || !(*client)->wait_for_server(60s)) {
    std::fprintf(stderr, "planner_worker %s: no map server\n", options.client_id.c_str());
    return r;
  }
  r.connected = true;
  Asker asker(**client, seed, set.points);
  if (auto s = (*client)->summary(); s && s->resolution_m > 0.0)
    asker.set_resolution(s->resolution_m);
  if (set.start_at_ms > 0) {
    std::this_thread::sleep_until(
        std::chrono::system_clock::time_point(std::chrono::milliseconds(set.start_at_ms)));
  }
  // Counted from here: the stats query above is set-up.
  const rgbd::planner::ClientCounters before = (*client)->counters();
  uint64_t timeouts = 0, wrong = 0, answered = 0;
  const auto start = Clock::now();
  const auto end = start + std::chrono::duration<double>(set.duration_s);
  auto next = start;
  for (size_t q = 0; Clock::now() < end; ++q) {
    if (set.rate > 0.0) {
      std::this_thread::sleep_until(next);
      next += std::chrono::duration_cast<Clock::duration>(
          std::chrono::duration<double>(1.0 / set.rate));
    }
    const std::string& type = set.types[q % set.types.size()];
    const auto t0 = Clock::now();
    Outcome o = type == "points" ? asker.points()
                : type == "ray"  ? asker.ray()
                : type == "box"  ? asker.box()
                                 : asker.elevation();
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    if (o.timeout) {
      // When in the run: a stall of the server or of the whole machine shows
      // as a burst of timeouts at one moment in every client.
      if (timeouts++ < 5)
        std::fprintf(stderr, "planner_worker %s: %s query lost (no reply in %d ms) at %.1f s\n",
                     options.client_id.c_str(), type.c_str(), set.timeout_ms,
                     std::chrono::duration<double>(t0 - start).count());
      continue;
    }
    if (o.answered) ++answered;
    r.latency_ms[type].push_back(ms);
    if (!o.wrong.empty() && wrong++ < 5)
      std::fprintf(stderr, "planner_worker %s: wrong %s answer: %s\n", options.client_id.c_str(),
                   type.c_str(), o.wrong.c_str());
  }
  const rgbd::planner::ClientCounters after = (*client)->counters();
  r.counters = {{"requests", after.requests - before.requests},
                {"replies", after.replies - before.replies},
                {"answered", answered},
                {"timeouts", timeouts},
                {"client_timeouts", after.timeouts - before.timeouts},
                {"refused", after.errors - before.errors},
                {"stray", after.stray_replies - before.stray_replies},
                {"mismatched", after.mismatched - before.mismatched},
                {"wrong", wrong}};
  return r;
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string item; std::getline(in, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  rgbd::planner::ClientOptions options;
  Settings set;
  int clients = 1;
  std::string out_path;
  std::string mix = "points,ray,box,elevation";
  uint32_t seed = 1;
  CLI::App app{"planner_worker: planner clients asking the map server a mix of queries"};
  app.add_option("--domain", options.domain, "DDS domain id")->capture_default_str();
  app.add_option("--dds-xml", options.dds_xml, "Fast DDS XML profiles")->required();
  app.add_option("--client-id", options.client_id, "planner client id")->required();
  app.add_option("--clients", clients, "planner clients in this process, each on its own thread")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  app.add_option("--duration", set.duration_s, "seconds of querying")->capture_default_str();
  app.add_option("--rate", set.rate,
                 "queries per second of each client; 0: as fast as replies come")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--start-at", set.start_at_ms, "start querying at this Unix time (ms)");
  app.add_option("--points", set.points, "points per points query")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  app.add_option("--timeout-ms", set.timeout_ms, "a reply later than this is lost")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--mix", mix, "query types, taken in turn")->capture_default_str();
  app.add_option("--seed", seed, "random seed (client k uses seed + k)")->capture_default_str();
  app.add_option("--out", out_path, "results file for the parent")->required();
  CLI11_PARSE(app, argc, argv);
  set.types = split(mix);
  if (set.types.empty()) {
    std::fprintf(stderr, "planner_worker: --mix names no query type\n");
    return 2;
  }
  for (const auto& t : set.types) {
    if (t != "points" && t != "ray" && t != "box" && t != "elevation") {
      std::fprintf(stderr, "planner_worker: unknown query type '%s'\n", t.c_str());
      return 2;
    }
  }
  std::vector<ClientResult> results(static_cast<size_t>(clients));
  std::vector<std::thread> threads;
  const auto start = Clock::now();
  for (int k = 0; k < clients; ++k) {
    rgbd::planner::ClientOptions o = options;
    if (clients > 1) o.client_id += "-" + std::to_string(k);
    threads.emplace_back([&results, &set, o, k, seed] {
      results[static_cast<size_t>(k)] = run_client(o, seed + static_cast<uint32_t>(k), set);
    });
  }
  for (auto& t : threads) t.join();
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  std::map<std::string, uint64_t> counters;
  std::map<std::string, std::vector<double>> latency_ms;
  for (const ClientResult& r : results) {
    if (!r.connected) return 1;
    for (const auto& [k, v] : r.counters) counters[k] += v;
    for (const auto& [type, v] : r.latency_ms)
      latency_ms[type].insert(latency_ms[type].end(), v.begin(), v.end());
  }

  std::ofstream out(out_path + ".tmp");
  out << "seconds " << seconds << "\n";
  for (const auto& [k, v] : counters) out << k << " " << v << "\n";
  for (const auto& [type, values] : latency_ms) {
    out << "latency " << type << " " << values.size();
    for (double v : values) out << " " << v;
    out << "\n";
  }
  out.close();
  std::rename((out_path + ".tmp").c_str(), out_path.c_str());
  return 0;
}
