// SLAM throughput with 0 and with N viewers attached (issue: viewers must not
// slow the SLAM). Each run is the real chain on one host: sensor_agent
// replaying a recording of fr1_xyz at the reliable pace (the next frame goes
// as soon as the server acknowledges, so the agent's rate is the server's
// throughput), slam_server --dds, map_server, and N slam_viewer processes,
// each with one WebSocket client reading every message as a browser does.
// Reports frames/s (median of the repetitions) and the ratio to 0 viewers,
// the CPU of one viewer per SLAM frame (all viewers' CPU over the run, from
// the agent's start until the last map update reached them, divided by the
// frames and the viewers), the SLAM server's CPU per frame, and what the
// viewers received. By default (--settle true) each run starts once the
// viewers are idle, and their start-up CPU (participant, discovery) is
// reported apart; --settle false starts it as soon as their HTTP port
// answers, so a short run also carries their start-up.
// --pace recorded instead sends at the camera's 30 Hz: then the figure says
// whether the SLAM still keeps real time with the viewers attached.
// --foxglove compares N viewers without and with a Foxglove client each
// (clients/viewer/foxglove/foxglove_check.js: subscribes to every channel and
// decodes every message), instead of 0 viewers and N; it also reports the
// Foxglove messages received and the Foxglove clients' own CPU per frame. The
// Foxglove clients connect and subscribe before the run (and before settling).
// Usage: viewer_load_benchmark [--viewers 8] [--repetitions 3] [--frames 200]
//                              [--pace reliable|recorded] [--domain-base 190]
//                              [--settle true|false] [--bin-dir DIR] [--viewer-config FILE]
//                              [--foxglove]
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "tests/benchmarks/bench_util.hpp"
#include "tests/process_util.hpp"
#include "tests/web_client.hpp"
#include "tests/webdriver.hpp"

namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;
using rgbd::test::ChildProcess;

std::string kBin = RGBD_BIN_DIR;  // --bin-dir: another build's executables (a baseline)
std::string g_viewer_config;      // --viewer-config: every viewer's --config
const std::string kXml = std::string(RGBD_SOURCE_DIR) + "/deploy/dds/one_host.xml";
const std::string kFoxgloveDir = std::string(RGBD_SOURCE_DIR) + "/clients/viewer/foxglove";
constexpr size_t kFoxgloveChannels = 6;  // slam_viewer's /foxglove channels (foxglove_test)

using rgbd::bench::cpu_seconds;
using rgbd::bench::median;

struct RunResult {
  double fps = 0.0;
  double viewer_cpu_ms_per_frame = 0.0;  // all viewers together
  double server_cpu_ms_per_frame = 0.0;  // slam_server
  double client_cpu_ms_per_frame = 0.0;  // this process: the WebSocket clients
  double viewer_startup_cpu_ms = 0.0;    // one viewer (mean): from its start until it settled
  double settle_s = 0.0;                 // how long the viewers took to settle
  uint64_t browser_messages = 0;         // all WebSocket clients together
  uint64_t browser_bytes = 0;
  uint64_t min_viewer_poses = 0;  // the viewer that received the fewest poses
  uint64_t min_viewer_voxels = 0;
  uint64_t foxglove_messages = 0;          // all Foxglove clients together
  double foxglove_cpu_ms_per_frame = 0.0;  // the Node.js clients themselves, all together
  bool ok = false;
};

// What every run shares.
struct Setup {
  std::string recording;
  int frames = 0;
  std::string pace;
  fs::path dir;
  int domain_base = 0;
  bool settle = true;
};

// Total CPU seconds of `processes`.
double total_cpu(const std::vector<std::unique_ptr<ChildProcess>>& processes) {
  double s = 0.0;
  for (const auto& p : processes) s += cpu_seconds(p->pid());
  return s;
}

nlohmann::json read_json(const fs::path& file) {
  std::ifstream in(file);
  std::stringstream text;
  text << in.rdbuf();
  return nlohmann::json::parse(text.str(), nullptr, false);
}

// One run with `viewers` viewers, and with a Foxglove client on each if `foxglove`.
RunResult run_once(const Setup& setup, int viewers, bool foxglove, int run_id) {
  RunResult r;
  const fs::path& dir = setup.dir;
  const int frames = setup.frames;
  const std::string domain = std::to_string(setup.domain_base + run_id % 10);
  const std::string tag = std::to_string(run_id);
  ChildProcess mapper({kBin + "/map_server", "--domain", domain, "--dds-xml", kXml},
                      (dir / ("map_" + tag + ".log")).string());
  ChildProcess server({kBin + "/slam_server", "--dds", "--domain", domain, "--dds-xml", kXml,
                       "--trajectory", (dir / ("trajectory_" + tag + ".txt")).string()},
                      (dir / ("server_" + tag + ".log")).string());
  std::vector<std::unique_ptr<ChildProcess>> viewer_processes;
  std::vector<uint16_t> ports;
  for (int i = 0; i < viewers; ++i) {
    ports.push_back(rgbd::test::free_tcp_port());
    std::vector<std::string> args{kBin + "/slam_viewer",
                                  "--name",
                                  "v" + std::to_string(i),
                                  "--port",
                                  std::to_string(ports.back()),
                                  "--domain",
                                  domain,
                                  "--dds-xml",
                                  kXml,
                                  "--log-level",
                                  "warn"};
    if (!g_viewer_config.empty()) args.insert(args.end(), {"--config", g_viewer_config});
    viewer_processes.push_back(std::make_unique<ChildProcess>(
        args, (dir / ("viewer_" + tag + "_" + std::to_string(i) + ".log")).string()));
  }
  for (uint16_t port : ports) {
    for (int i = 0; i < 200 && rgbd::test::http_get(port, "/api/state").status != 200; ++i)
      std::this_thread::sleep_for(50ms);
  }
  std::atomic<bool> stop{false};
  std::atomic<uint64_t> messages{0}, bytes{0};
  std::vector<std::thread> browsers;
  for (uint16_t port : ports) {
    browsers.emplace_back([&, port] {
      rgbd::test::WebSocketClient ws;
      if (!ws.connect(port)) return;
      while (!stop) {
        auto m = ws.read(200ms);
        if (ws.closed()) return;
        if (!m) continue;
        ++messages;
        bytes += m->bytes.size();
      }
    });
  }
  // Foxglove clients (one a viewer), connected and subscribed before the run.
  std::vector<std::unique_ptr<ChildProcess>> fox_clients;
  std::vector<fs::path> fox_files;
  for (size_t i = 0; foxglove && i < ports.size(); ++i) {
    const std::string name = "foxglove_" + tag + "_" + std::to_string(i);
    fox_files.push_back(dir / (name + ".json"));
    fox_clients.push_back(std::make_unique<ChildProcess>(
        std::vector<std::string>{"/usr/bin/env", "node", kFoxgloveDir + "/foxglove_check.js",
                                 "--url",
                                 "ws://127.0.0.1:" + std::to_string(ports[i]) + "/foxglove",
                                 "--out", fox_files.back().string()},
        (dir / (name + ".log")).string()));
  }
  bool fox_ready = true;
  for (const fs::path& file : fox_files) {
    bool ready = false;
    for (int i = 0; i < 300 && !ready; ++i) {  // 30 s
      const auto seen = read_json(file);
      ready = seen.is_object() && seen.value("connected", false) &&
              seen["channels"].size() == kFoxgloveChannels;
      if (!ready) std::this_thread::sleep_for(100ms);
    }
    if (!ready)
      std::fprintf(stderr,
                   "run %d: a Foxglove client did not connect and subscribe to %zu channels "
                   "within 30 s: %s\n",
                   run_id, kFoxgloveChannels, file.c_str());
    fox_ready = fox_ready && ready;
  }
  // The viewers' start-up (participant, discovery of every process and of
  // each other, the first samples) is paid once per viewer, not per frame:
  // with --settle, the run starts once they are idle (over 1 s, less than
  // 10 ms of CPU each), and that start-up is reported on its own.
  const auto settle_start = std::chrono::steady_clock::now();
  if (setup.settle && viewers > 0 && fox_ready) {
    double last = total_cpu(viewer_processes);
    const auto deadline = settle_start + 30s;
    while (std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(1s);
      const double now = total_cpu(viewer_processes);
      const bool idle = now - last < 0.010 * viewers;
      last = now;
      if (idle) break;
    }
    if (std::chrono::steady_clock::now() >= deadline)
      std::fprintf(stderr, "run %d: the viewers did not settle within 30 s\n", run_id);
  }
  r.settle_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - settle_start).count();
  std::vector<double> cpu_before, fox_cpu_before;
  for (auto& v : viewer_processes) cpu_before.push_back(cpu_seconds(v->pid()));
  for (auto& c : fox_clients) fox_cpu_before.push_back(cpu_seconds(c->pid()));
  if (viewers > 0) r.viewer_startup_cpu_ms = 1000.0 * total_cpu(viewer_processes) / viewers;
  const double server_cpu_before = cpu_seconds(server.pid());
  const double client_cpu_before = cpu_seconds(::getpid());
  double server_cpu = 0.0;

  ChildProcess agent({kBin + "/sensor_agent", "--source", "recording:" + setup.recording, "--pace",
                      setup.pace, "--qos", "replay", "--max-frames", std::to_string(frames),
                      "--domain", domain, "--dds-xml", kXml},
                     (dir / ("agent_" + tag + ".log")).string());
  const int agent_rc = agent.wait(300s);
  server_cpu = cpu_seconds(server.pid()) - server_cpu_before;  // before its final solve and exit
  const int server_rc = server.wait(120s);
  r.fps = rgbd::bench::value_after(agent.output(), "fps");
  std::this_thread::sleep_for(1500ms);  // the last map update (0.5 s period) reaches the viewers
  double viewer_cpu = 0.0;
  r.min_viewer_poses = viewers > 0 ? UINT64_MAX : 0;
  r.min_viewer_voxels = viewers > 0 ? UINT64_MAX : 0;
  for (size_t i = 0; i < viewer_processes.size(); ++i) {
    viewer_cpu += cpu_seconds(viewer_processes[i]->pid()) - cpu_before[i];
    const auto state =
        nlohmann::json::parse(rgbd::test::http_get(ports[i], "/api/state").body, nullptr, false);
    if (state.is_discarded()) continue;
    r.min_viewer_poses = std::min<uint64_t>(r.min_viewer_poses, state["poses"].get<uint64_t>());
    r.min_viewer_voxels = std::min<uint64_t>(r.min_viewer_voxels, state["voxels"].get<uint64_t>());
  }
  r.viewer_cpu_ms_per_frame = frames > 0 ? 1000.0 * viewer_cpu / frames : 0.0;
  r.server_cpu_ms_per_frame = frames > 0 ? 1000.0 * server_cpu / frames : 0.0;
  r.client_cpu_ms_per_frame =
      frames > 0 ? 1000.0 * (cpu_seconds(::getpid()) - client_cpu_before) / frames : 0.0;
  stop = true;
  for (auto& t : browsers) t.join();
  r.browser_messages = messages;
  r.browser_bytes = bytes;
  double fox_cpu = 0.0;
  for (size_t i = 0; i < fox_clients.size(); ++i)
    fox_cpu += cpu_seconds(fox_clients[i]->pid()) - fox_cpu_before[i];
  r.foxglove_cpu_ms_per_frame = frames > 0 ? 1000.0 * fox_cpu / frames : 0.0;
  for (size_t i = 0; i < fox_clients.size(); ++i) {
    fox_clients[i]->signal(SIGTERM);  // it writes what it saw on SIGTERM
    fox_clients[i]->wait(10s);
    const auto seen = read_json(fox_files[i]);
    if (!seen.is_object()) continue;
    for (const auto& [topic, channel] : seen["channels"].items())
      r.foxglove_messages += channel.value("messages", 0);
  }
  for (auto& v : viewer_processes) {
    v->signal(SIGTERM);
    v->wait(10s);
  }
  mapper.signal(SIGTERM);
  mapper.wait(60s);
  r.ok = agent_rc == 0 && server_rc == 0 && r.fps > 0 && fox_ready;
  if (!r.ok)
    std::fprintf(stderr, "run %d failed (agent %d, server %d):\n%s\n%s\n", run_id, agent_rc,
                 server_rc, agent.output().c_str(), server.output().c_str());
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  std::string dataset = std::string(RGBD_SOURCE_DIR) + "/../shared/data/rgbd_dataset_freiburg1_xyz";
  int viewers = 8;
  int repetitions = 3;
  int frames = 200;
  std::string pace = "reliable";
  int domain_base = 190;
  bool settle = true;
  bool foxglove = false;
  CLI::App app{"SLAM throughput over DDS with 0 and with N slam_viewer processes attached"};
  app.add_option("--dataset", dataset, "TUM folder")->capture_default_str();
  app.add_option("--viewers", viewers, "viewer processes of the loaded runs")
      ->capture_default_str();
  app.add_option("--repetitions", repetitions, "runs of each case")->capture_default_str();
  app.add_option("--frames", frames, "frames per run")->capture_default_str();
  app.add_option("--pace", pace, "agent pace: reliable (throughput) or recorded (30 Hz)")
      ->check(CLI::IsMember({"reliable", "recorded"}))
      ->capture_default_str();
  app.add_option("--domain-base", domain_base,
                 "DDS domains of the runs: this and the next 9 (the recording uses the one before)")
      ->check(CLI::Range(1, 222))
      ->capture_default_str();
  app.add_option("--settle", settle,
                 "start each run once the viewers are idle (their start-up reported apart); "
                 "false: as soon as their HTTP port answers, start-up inside the run")
      ->capture_default_str();
  app.add_option("--bin-dir", kBin, "executables to run (another build's, for a baseline)")
      ->capture_default_str();
  app.add_option("--viewer-config", g_viewer_config, "every viewer's --config (YAML)");
  app.add_flag("--foxglove", foxglove,
               "compare N viewers without and with a Foxglove client each (not 0 viewers and N)");
  CLI11_PARSE(app, argc, argv);
  if (!fs::is_directory(dataset)) {
    std::fprintf(stderr, "viewer_load_benchmark: no dataset at %s\n", dataset.c_str());
    return 2;
  }
  if (foxglove && !fs::exists(kFoxgloveDir + "/node_modules/@foxglove/ws-protocol")) {
    std::fprintf(stderr,
                 "viewer_load_benchmark: --foxglove needs the Foxglove client's packages: "
                 "cd %s && npm ci\n",
                 kFoxgloveDir.c_str());
    return 2;
  }
  if (foxglove && viewers < 1) {
    std::fprintf(stderr, "viewer_load_benchmark: --foxglove needs --viewers 1 or more\n");
    return 2;
  }
  const fs::path dir = fs::temp_directory_path() / ("viewer_load_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string recording = (dir / "fr1.rgbdrec").string();
  const Setup setup{recording, frames, pace, dir, domain_base, settle};

  // One recording, so every run sends the same bytes and the agent costs
  // ~1 ms per frame (no PNG decoding) on the shared two cores.
  std::fprintf(stderr, "recording %d frames of %s ...\n", frames, dataset.c_str());
  {
    const std::string warmup_domain = std::to_string(domain_base - 1);
    ChildProcess server({kBin + "/slam_server", "--dds", "--domain", warmup_domain, "--dds-xml",
                         kXml, "--trajectory", (dir / "warmup.txt").string()},
                        (dir / "warmup_server.log").string());
    ChildProcess agent({kBin + "/sensor_agent", "--source", "tum:" + dataset, "--pace", "reliable",
                        "--max-frames", std::to_string(frames), "--record", recording, "--domain",
                        warmup_domain, "--dds-xml", kXml},
                       (dir / "warmup_agent.log").string());
    if (agent.wait(300s) != 0 || server.wait(120s) != 0) {
      std::fprintf(stderr, "recording failed:\n%s\n", agent.output().c_str());
      return 1;
    }
  }

  // The two cases: 0 viewers and N, or (--foxglove) N viewers without and
  // with a Foxglove client each.
  const int case_viewers[2] = {foxglove ? viewers : 0, viewers};
  const bool case_foxglove[2] = {false, foxglove};
  std::vector<double> fps[2];
  std::vector<double> viewer_cpu_each[2];  // ms per SLAM frame of one viewer, per run
  std::vector<double> fox_cpu_each;        // ms per SLAM frame of one Foxglove client, per run
  RunResult last[2];
  int run_id = 0;
  for (int rep = 0; rep < repetitions; ++rep) {
    for (int c = 0; c < 2; ++c) {
      const int n = case_viewers[c];
      const bool fox = case_foxglove[c];
      const RunResult r = run_once(setup, n, fox, run_id++);
      if (!r.ok) return 1;
      std::fprintf(
          stderr,
          "  repetition %d, %d viewers%s: %.1f frames/s, %.3f viewer CPU ms per SLAM frame "
          "each, slam_server %.1f CPU ms/frame; viewer start-up %.0f CPU ms each, "
          "settled after %.1f s (load %.1f)\n",
          rep + 1, n, fox ? " + Foxglove clients" : "", r.fps,
          n > 0 ? r.viewer_cpu_ms_per_frame / n : 0.0, r.server_cpu_ms_per_frame,
          r.viewer_startup_cpu_ms, r.settle_s, rgbd::bench::load_average());
      fps[c].push_back(r.fps);
      if (n > 0) viewer_cpu_each[c].push_back(r.viewer_cpu_ms_per_frame / n);
      if (fox) fox_cpu_each.push_back(r.foxglove_cpu_ms_per_frame / n);
      last[c] = r;
    }
  }
  const double base = median(fps[0]), loaded = median(fps[1]);
  std::printf(
      "viewers  foxglove clients  frames/s (median of %d)  ratio  viewer CPU ms/frame (all)  "
      "(each)  slam_server CPU ms/frame  WS clients CPU ms/frame  browser msgs  browser MB  "
      "min poses/viewer  min voxels/viewer  foxglove msgs  foxglove client CPU ms/frame (all)\n",
      repetitions);
  for (int c = 0; c < 2; ++c) {
    const RunResult& r = last[c];
    const int n = case_viewers[c];
    std::printf(
        "%7d  %16d  %24.1f  %5.3f  %25.2f  %6.3f  %24.2f  %23.2f  %12llu  %10.1f  %16llu  %17llu  "
        "%13llu  %34.2f\n",
        n, case_foxglove[c] ? n : 0, median(fps[c]), median(fps[c]) / base,
        r.viewer_cpu_ms_per_frame, n > 0 ? r.viewer_cpu_ms_per_frame / n : 0.0,
        r.server_cpu_ms_per_frame, r.client_cpu_ms_per_frame,
        static_cast<unsigned long long>(r.browser_messages), r.browser_bytes / 1e6,
        static_cast<unsigned long long>(r.min_viewer_poses),
        static_cast<unsigned long long>(r.min_viewer_voxels),
        static_cast<unsigned long long>(r.foxglove_messages), r.foxglove_cpu_ms_per_frame);
  }
  const char* viewer_state = settle ? ", viewers settled" : ", viewers starting";
  if (foxglove) {
    std::printf(
        "throughput ratio with a Foxglove client on each of %d viewers vs without (pace %s%s): "
        "%.3f\n",
        viewers, pace.c_str(), viewer_state, loaded / base);
    std::printf(
        "CPU of one viewer per SLAM frame (median of %d runs): %.3f ms without, %.3f ms with a "
        "Foxglove client\n",
        repetitions, median(viewer_cpu_each[0]), median(viewer_cpu_each[1]));
    std::printf("CPU of one Foxglove client per SLAM frame (median of %d runs): %.3f ms\n",
                repetitions, median(fox_cpu_each));
  } else {
    std::printf("throughput ratio with %d viewers (pace %s%s): %.3f\n", viewers, pace.c_str(),
                viewer_state, loaded / base);
    std::printf("CPU of one viewer per SLAM frame (median of %d runs): %.3f ms\n", repetitions,
                median(viewer_cpu_each[1]));
  }
  fs::remove_all(dir);
  return 0;
}
