// soak_benchmark: the whole chain for --duration seconds with the agent
// looping a recording of fr1_xyz (issue 8: resident memory flat after the
// warm-up, with the map's own growth accounted for). A loop is a revisit of
// the same place: the SLAM keeps one map, the map server integrates the
// keyframes it is given. Processes: sensor_agent (--loop, --pace recorded),
// slam_server --dds, map_server, slam_viewer with one WebSocket client, and
// one planner_worker. Every second: VmRSS of each process plus what each
// holds for the map (slam frames and keyframes from the status topics, the
// map server's keyframes, tree nodes and bytes from a stats query, the
// viewer's keyframe clouds and voxels from /api/state), into a CSV; at the
// end the growth after the warm-up per process, in MB and MB/min (end minus
// warm-up sample, and a least-squares slope), next to the map's growth.
// Usage: soak_benchmark [--duration 600] [--warmup 60] [--csv soak.csv]
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "clients/planner/planner_client.hpp"
#include "common/timing.hpp"
#include "tests/benchmarks/bench_util.hpp"
#include "tests/benchmarks/status_watcher.hpp"
#include "tests/process_util.hpp"
#include "tests/web_client.hpp"
#include "tests/webdriver.hpp"

namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using rgbd::test::ChildProcess;

const std::string kBin = RGBD_BIN_DIR;
const std::string kWorker = RGBD_PLANNER_WORKER;
const std::string kXml = std::string(RGBD_SOURCE_DIR) + "/deploy/dds/one_host.xml";
const std::vector<std::string> kProcesses = {"sensor_agent", "slam_server", "map_server",
                                             "slam_viewer", "planner"};

struct Sample {
  double t = 0.0;
  double load = 0.0;
  std::map<std::string, uint64_t> rss_kb;
  uint64_t slam_frames = 0, slam_keyframes = 0;
  uint64_t map_keyframes = 0, map_nodes = 0, map_bytes = 0;
  uint64_t viewer_keyframes = 0, viewer_cloud_points = 0, viewer_voxels = 0, viewer_poses = 0;
};

// Least-squares slope of y over t (per second).
double slope(const std::vector<std::pair<double, double>>& points) {
  if (points.size() < 2) return 0.0;
  double st = 0, sy = 0, stt = 0, sty = 0;
  for (const auto& [t, y] : points) {
    st += t;
    sy += y;
    stt += t * t;
    sty += t * y;
  }
  const double n = static_cast<double>(points.size());
  const double d = n * stt - st * st;
  return d == 0.0 ? 0.0 : (n * sty - st * sy) / d;
}

}  // namespace

int main(int argc, char** argv) {
  std::string dataset = std::string(RGBD_SOURCE_DIR) + "/../shared/data/rgbd_dataset_freiburg1_xyz";
  double duration_s = 600.0;
  double warmup_s = 60.0;
  double planner_rate = 50.0;
  std::string pace = "recorded";
  std::string csv_path = "soak.csv";
  uint32_t domain = 225;
  bool keep = false;
  CLI::App app{
      "soak_benchmark: the chain with a looping replay, resident memory of every process each "
      "second, growth after the warm-up next to the map's own growth"};
  app.add_option("--dataset", dataset, "TUM folder, recorded once and looped")
      ->capture_default_str();
  app.add_option("--duration", duration_s, "seconds of the soak")->capture_default_str();
  app.add_option("--warmup", warmup_s, "growth is measured from this second on")
      ->capture_default_str();
  app.add_option("--pace", pace, "agent pace: recorded (30 Hz) or reliable (as fast as SLAM)")
      ->check(CLI::IsMember({"reliable", "recorded"}))
      ->capture_default_str();
  app.add_option("--planner-rate", planner_rate, "the planner's queries per second; 0: full speed")
      ->capture_default_str();
  app.add_option("--csv", csv_path, "samples, one line per second")->capture_default_str();
  app.add_option("--domain", domain, "DDS domain id")->capture_default_str();
  app.add_flag("--keep-logs", keep, "keep the temporary folder with every process's log");
  CLI11_PARSE(app, argc, argv);
  if (!fs::is_directory(dataset)) {
    std::fprintf(stderr, "soak_benchmark: no dataset at %s\n", dataset.c_str());
    return 2;
  }
  if (warmup_s >= duration_s) {
    std::fprintf(stderr, "soak_benchmark: --warmup must be shorter than --duration\n");
    return 2;
  }
  const fs::path dir = fs::temp_directory_path() / ("soak_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string recording = (dir / "fr1.rgbdrec").string();
  if (std::string failed = rgbd::bench::record_dataset(kBin, kXml, dataset, recording, domain + 1,
                                                       (dir / "record.log").string());
      !failed.empty()) {
    std::fprintf(stderr, "%s\n", failed.c_str());
    return 1;
  }
  const std::string d = std::to_string(domain);
  std::string error;
  auto watcher = rgbd::bench::StatusWatcher::create(kXml, domain, &error);
  if (!watcher) {
    std::fprintf(stderr, "status watcher: %s\n", error.c_str());
    return 1;
  }
  const uint16_t port = rgbd::test::free_tcp_port();
  ChildProcess mapper({kBin + "/map_server", "--domain", d, "--dds-xml", kXml, "--map-out",
                       (dir / "map.bt").string()},
                      (dir / "map.log").string());
  ChildProcess server({kBin + "/slam_server", "--dds", "--domain", d, "--dds-xml", kXml,
                       "--trajectory", (dir / "trajectory.txt").string()},
                      (dir / "server.log").string());
  ChildProcess viewer({kBin + "/slam_viewer", "--name", "soak", "--port", std::to_string(port),
                       "--domain", d, "--dds-xml", kXml, "--log-level", "warn"},
                      (dir / "viewer.log").string());
  for (int i = 0; i < 200 && rgbd::test::http_get(port, "/api/state").status != 200; ++i)
    std::this_thread::sleep_for(50ms);
  // A browser: reads every message, as the page does.
  std::atomic<bool> stop{false};
  std::atomic<uint64_t> browser_messages{0};
  std::thread browser([&] {
    rgbd::test::WebSocketClient ws;
    if (!ws.connect(port)) return;
    while (!stop) {
      auto m = ws.read(200ms);
      if (ws.closed()) return;
      if (m) ++browser_messages;
    }
  });
  const fs::path planner_out = dir / "planner.txt";
  ChildProcess planner({kWorker, "--domain", d, "--dds-xml", kXml, "--client-id", "soak-planner",
                        "--duration", std::to_string(duration_s), "--rate",
                        std::to_string(planner_rate), "--out", planner_out.string()},
                       (dir / "planner.log").string());
  ChildProcess agent({kBin + "/sensor_agent", "--source", "recording:" + recording, "--loop",
                      "--pace", pace, "--qos", "replay", "--domain", d, "--dds-xml", kXml},
                     (dir / "agent.log").string());
  rgbd::planner::ClientOptions options;
  options.dds_xml = kXml;
  options.domain = domain;
  options.client_id = "soak-sampler";
  auto stats_client = rgbd::planner::PlannerClient::connect(options);
  if (!stats_client || !(*stats_client)->wait_for_server(30s)) {
    std::fprintf(stderr, "soak_benchmark: no map server\n");
    return 1;
  }
  const std::map<std::string, pid_t> pids = {{"sensor_agent", agent.pid()},
                                             {"slam_server", server.pid()},
                                             {"map_server", mapper.pid()},
                                             {"slam_viewer", viewer.pid()},
                                             {"planner", planner.pid()}};

  std::ofstream csv(csv_path);
  csv << "t_s,load1";
  for (const auto& p : kProcesses) csv << ",rss_" << p << "_kb";
  csv << ",slam_frames,slam_keyframes,map_keyframes,map_nodes,map_bytes,viewer_keyframes,"
         "viewer_cloud_points,viewer_voxels,viewer_poses\n";
  std::vector<Sample> samples;
  const auto start = Clock::now();
  std::fprintf(stderr, "soak: %.0f s, samples in %s, logs in %s\n", duration_s, csv_path.c_str(),
               dir.c_str());
  for (int second = 0; second <= static_cast<int>(duration_s); ++second) {
    std::this_thread::sleep_until(start + std::chrono::seconds(second));
    Sample s;
    s.t = std::chrono::duration<double>(Clock::now() - start).count();
    s.load = rgbd::bench::load_average();
    for (const auto& [name, pid] : pids) s.rss_kb[name] = rgbd::bench::rss_kb(pid);
    if (auto st = watcher->latest("slam_server")) s.slam_frames = st->frames_out;
    if (auto st = watcher->latest("map_server")) s.slam_keyframes = st->frames_in;
    if (auto st = (*stats_client)->summary()) {
      s.map_keyframes = st->keyframes;
      s.map_nodes = st->tree_nodes;
      s.map_bytes = st->memory_bytes;
    }
    const auto state =
        nlohmann::json::parse(rgbd::test::http_get(port, "/api/state").body, nullptr, false);
    if (!state.is_discarded() && state.is_object()) {
      s.viewer_keyframes = state.value("keyframes", uint64_t{0});
      s.viewer_cloud_points = state.value("cloud_points", uint64_t{0});
      s.viewer_voxels = state.value("voxels", uint64_t{0});
      s.viewer_poses = state.value("poses", uint64_t{0});
    }
    csv << s.t << "," << s.load;
    for (const auto& p : kProcesses) csv << "," << s.rss_kb[p];
    csv << "," << s.slam_frames << "," << s.slam_keyframes << "," << s.map_keyframes << ","
        << s.map_nodes << "," << s.map_bytes << "," << s.viewer_keyframes << ","
        << s.viewer_cloud_points << "," << s.viewer_voxels << "," << s.viewer_poses << "\n";
    csv.flush();
    if (second % 30 == 0) {
      std::fprintf(stderr, "  %4d s: frames %llu, keyframes %llu, RSS MB", second,
                   static_cast<unsigned long long>(s.slam_frames),
                   static_cast<unsigned long long>(s.map_keyframes));
      for (const auto& p : kProcesses)
        std::fprintf(stderr, " %s %.1f", p.c_str(), s.rss_kb[p] / 1e3);
      std::fprintf(stderr, "\n");
    }
    samples.push_back(std::move(s));
    if (!agent.running() || !server.running() || !mapper.running() || !viewer.running()) {
      std::fprintf(stderr, "soak_benchmark: a process left early\n");
      break;
    }
  }
  const int planner_rc = planner.wait(60s);
  agent.signal(SIGTERM);  // ends the stream: the server solves, writes and leaves
  const int agent_rc = agent.wait(120s);
  const int server_rc = server.wait(300s);
  stop = true;
  browser.join();
  viewer.signal(SIGTERM);
  const int viewer_rc = viewer.wait(30s);
  mapper.signal(SIGTERM);
  const int mapper_rc = mapper.wait(300s);

  // The warm-up sample: the first at or after --warmup.
  size_t w = 0;
  while (w + 1 < samples.size() && samples[w].t < warmup_s) ++w;
  const Sample& a = samples[w];
  const Sample& b = samples.back();
  const double minutes = (b.t - a.t) / 60.0;
  std::printf(
      "soak_benchmark: %.0f s, agent pace %s looping %s, planner at %s\n", b.t, pace.c_str(),
      dataset.c_str(),
      planner_rate > 0 ? (std::to_string(planner_rate) + " queries/s").c_str() : "full speed");
  std::printf("load average (1 min): %.2f at the warm-up, %.2f at the end\n", a.load, b.load);
  // What the map itself adds after the warm-up, per process: slam_server
  // keeps every published keyframe sample (the agent's bytes, for late
  // joiners, up to its keyframe history), map_server its tree and clouds.
  const std::string agent_log = agent.output();
  const double frame_bytes = rgbd::bench::value_after(agent_log, "color_bytes_per_frame") +
                             rgbd::bench::value_after(agent_log, "depth_bytes_per_frame");
  std::map<std::string, double> explained_mb = {
      {"slam_server", static_cast<double>(b.slam_keyframes - a.slam_keyframes) * frame_bytes / 1e6},
      {"map_server", (static_cast<double>(b.map_bytes) - static_cast<double>(a.map_bytes)) / 1e6}};
  std::printf("\n%-13s %10s %10s %10s %10s %9s %12s %10s %10s %10s\n", "process", "RSS@0 MB",
              "RSS@warm", "RSS@end", "max MB", "growth", "MB/min", "slope/min", "map MB",
              "rest MB");
  for (const auto& p : kProcesses) {
    double peak = 0.0;
    std::vector<std::pair<double, double>> points;
    for (size_t i = 0; i < samples.size(); ++i) {
      const double mb = samples[i].rss_kb.at(p) / 1e3;
      peak = std::max(peak, mb);
      if (i >= w) points.emplace_back(samples[i].t, mb);
    }
    const double ma = a.rss_kb.at(p) / 1e3, mb = b.rss_kb.at(p) / 1e3;
    const double map_mb = explained_mb.count(p) ? explained_mb.at(p) : 0.0;
    std::printf("%-13s %10.1f %10.1f %10.1f %10.1f %9.1f %12.2f %10.2f %10.1f %10.1f\n", p.c_str(),
                samples.front().rss_kb.at(p) / 1e3, ma, mb, peak, mb - ma,
                minutes > 0 ? (mb - ma) / minutes : 0.0, 60.0 * slope(points), map_mb,
                mb - ma - map_mb);
  }
  auto grew = [&](const char* what, double x, double y, const char* unit) {
    std::printf("  %-34s %12.1f -> %12.1f %s (+%.1f)\n", what, x, y, unit, y - x);
  };
  std::printf("\nthe map's own growth from the warm-up (%.0f s) to the end (%.0f s):\n", a.t, b.t);
  grew("slam_server frames (poses kept)", a.slam_frames, b.slam_frames, "");
  grew("slam_server keyframes", a.slam_keyframes, b.slam_keyframes, "");
  grew("map_server keyframes", a.map_keyframes, b.map_keyframes, "");
  grew("map_server tree nodes", a.map_nodes, b.map_nodes, "");
  grew("map_server tree + clouds", a.map_bytes / 1e6, b.map_bytes / 1e6, "MB");
  grew("viewer keyframes", a.viewer_keyframes, b.viewer_keyframes, "");
  grew("viewer cloud points", a.viewer_cloud_points, b.viewer_cloud_points, "");
  grew("viewer voxels", a.viewer_voxels, b.viewer_voxels, "");
  std::printf(
      "  (map MB: slam_server = new keyframes x %.0f kB the agent sends per frame, kept in its "
      "keyframe history; map_server = its tree + clouds; rest = growth - map MB)\n",
      frame_bytes / 1e3);
  std::printf("browser messages read: %llu\n",
              static_cast<unsigned long long>(browser_messages.load()));
  {
    std::ifstream in(planner_out);
    std::stringstream text;
    text << in.rdbuf();
    std::string summary;
    for (std::string line; std::getline(text, line);)
      if (line.rfind("latency", 0) != 0) summary += " " + line;
    std::printf("planner:%s\n", summary.c_str());
  }
  std::printf("exit codes: agent %d, slam_server %d, map_server %d, viewer %d, planner %d\n",
              agent_rc, server_rc, mapper_rc, viewer_rc, planner_rc);
  std::printf("samples: %s\n", fs::absolute(csv_path).c_str());
  if (keep) {
    std::printf("logs in %s\n", dir.c_str());
  } else {
    fs::remove_all(dir);
  }
  return agent_rc == 0 && server_rc == 0 && mapper_rc == 0 && planner_rc == 0 ? 0 : 1;
}
