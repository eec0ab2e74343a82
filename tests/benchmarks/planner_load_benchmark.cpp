// planner_load_benchmark: N planner processes querying the map server at full
// speed during a mapping run (issue 8: no wrong or lost replies, latency per
// query type, what the load costs the mapping). Each case is the real chain on
// one host: sensor_agent looping a recording of fr1_xyz (--pace reliable: as
// fast as slam_server acknowledges, so its rate is the mapping throughput),
// slam_server --dds, map_server, and N planner_worker processes, each with
// --clients-per-process PlannerClients (each on its own thread and
// participant) asking points, ray, box and elevation queries in turn for
// --duration seconds, each as fast as its replies come or, with --rate, at a
// fixed rate (the paced mode). The case with 0 planners is the baseline.
// Throughput comes from the status topics' own stamps over the same window;
// the planners' CPU per reply from their processes' CPU time over it.
// Usage: planner_load_benchmark [--planners 8] [--clients-per-process 1] [--rate 0]
//                               [--points 64] [--duration 60] [--pace reliable|recorded]
#include <sys/wait.h>
#include <unistd.h>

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

#include "common/timing.hpp"
#include "tests/benchmarks/bench_util.hpp"
#include "tests/benchmarks/status_watcher.hpp"
#include "tests/process_util.hpp"

namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;
using rgbd::test::ChildProcess;

const std::string kBin = RGBD_BIN_DIR;
const std::string kWorker = RGBD_PLANNER_WORKER;
const std::string kXml = std::string(RGBD_SOURCE_DIR) + "/deploy/dds/one_host.xml";
const char* kTypes[] = {"points", "ray", "box", "elevation"};

int64_t unix_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// Busy and total jiffies of the whole machine (every process, other users'
// too): the two cores are shared.
std::pair<uint64_t, uint64_t> machine_jiffies() {
  std::ifstream in("/proc/stat");
  std::string cpu;
  in >> cpu;
  uint64_t v, total = 0, idle = 0;
  for (int i = 0; i < 8 && in >> v; ++i) {
    total += v;
    if (i == 3 || i == 4) idle += v;  // idle, iowait
  }
  return {total - idle, total};
}

struct WorkerResult {
  std::map<std::string, uint64_t> counters;
  std::map<std::string, std::vector<double>> latency_ms;
  bool ok = false;
};

WorkerResult read_worker(const fs::path& path) {
  WorkerResult r;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    std::string key;
    s >> key;
    if (key == "latency") {
      std::string type;
      size_t n = 0;
      s >> type >> n;
      auto& v = r.latency_ms[type];
      v.reserve(n);
      double x;
      while (s >> x) v.push_back(x);
    } else if (key == "seconds") {
      r.ok = true;
    } else {
      uint64_t n = 0;
      s >> n;
      r.counters[key] = n;
    }
  }
  return r;
}

struct CaseResult {
  bool ok = false;
  double slam_fps = 0.0;  // frames slam_server published a pose for, per second
  uint64_t slam_frames = 0;
  double map_kf_per_s = 0.0;  // keyframes map_server integrated, per second
  uint64_t map_keyframes = 0;
  uint64_t map_keyframes_total = 0;
  double window_s = 0.0;
  std::map<std::string, double> cpu_percent;  // of one core, over the window
  double planners_cpu_s = 0.0;                // every planner process, over the window
  double machine_busy_percent = 0.0;          // of both cores
  double load_before = 0.0, load_after = 0.0;
  std::map<std::string, uint64_t> counters;  // summed over the planners
  std::map<std::string, std::vector<double>> latency_ms;
  int workers_ok = 0;
  std::string map_summary;  // map_server's own request / reply count
};

CaseResult run_case(int planners, int clients_per_process, const std::string& recording,
                    const std::string& pace, double duration_s, int warmup_frames,
                    const std::string& worker_args, uint32_t domain, const fs::path& dir) {
  CaseResult r;
  const std::string d = std::to_string(domain);
  const std::string tag = std::to_string(planners);
  std::string error;
  auto watcher = rgbd::bench::StatusWatcher::create(kXml, domain, &error);
  if (!watcher) {
    std::fprintf(stderr, "status watcher: %s\n", error.c_str());
    return r;
  }
  ChildProcess mapper({kBin + "/map_server", "--domain", d, "--dds-xml", kXml},
                      (dir / ("map_" + tag + ".log")).string());
  ChildProcess server({kBin + "/slam_server", "--dds", "--domain", d, "--dds-xml", kXml,
                       "--trajectory", (dir / ("trajectory_" + tag + ".txt")).string()},
                      (dir / ("server_" + tag + ".log")).string());
  ChildProcess agent({kBin + "/sensor_agent", "--source", "recording:" + recording, "--loop",
                      "--pace", pace, "--qos", "replay", "--domain", d, "--dds-xml", kXml},
                     (dir / ("agent_" + tag + ".log")).string());
  // Past the start-up: the first keyframes and the first solves.
  const auto warm_deadline = std::chrono::steady_clock::now() + 180s;
  for (;;) {
    auto s = watcher->latest("slam_server");
    if (s && s->frames_out >= static_cast<uint64_t>(warmup_frames)) break;
    if (std::chrono::steady_clock::now() > warm_deadline || !agent.running() || !server.running()) {
      std::fprintf(stderr, "the mapping did not start:\n%s\n%s\n", agent.output().c_str(),
                   server.output().c_str());
      return r;
    }
    std::this_thread::sleep_for(100ms);
  }
  // Time to create every client's participant and match them on two cores
  // before the common start.
  const int64_t start_ms = unix_ms() + 3000 + 500 * planners * clients_per_process;
  std::vector<std::unique_ptr<ChildProcess>> workers;
  std::vector<fs::path> outs;
  for (int i = 0; i < planners; ++i) {
    outs.push_back(dir / ("planner_" + tag + "_" + std::to_string(i) + ".txt"));
    std::vector<std::string> args = {kWorker,
                                     "--domain",
                                     d,
                                     "--dds-xml",
                                     kXml,
                                     "--client-id",
                                     "load-" + std::to_string(i),
                                     "--clients",
                                     std::to_string(clients_per_process),
                                     "--seed",
                                     std::to_string(i + 1),
                                     "--duration",
                                     std::to_string(duration_s),
                                     "--start-at",
                                     std::to_string(start_ms),
                                     "--out",
                                     outs.back().string()};
    std::istringstream extra(worker_args);
    for (std::string a; extra >> a;) args.push_back(a);
    workers.push_back(std::make_unique<ChildProcess>(
        args, (dir / ("planner_" + tag + "_" + std::to_string(i) + ".log")).string()));
  }
  std::this_thread::sleep_until(
      std::chrono::system_clock::time_point(std::chrono::milliseconds(start_ms)));
  r.load_before = rgbd::bench::load_average();
  std::map<std::string, pid_t> pids = {
      {"sensor_agent", agent.pid()}, {"slam_server", server.pid()}, {"map_server", mapper.pid()}};
  std::map<std::string, double> cpu0;
  for (const auto& [name, pid] : pids) cpu0[name] = rgbd::bench::cpu_seconds(pid);
  double planners_cpu0 = 0.0;
  for (auto& w : workers) planners_cpu0 += rgbd::bench::cpu_seconds(w->pid());
  const auto machine0 = machine_jiffies();
  const int64_t t0_ns = rgbd::unix_time_ns();
  std::this_thread::sleep_for(std::chrono::duration<double>(duration_s));
  const int64_t t1_ns = rgbd::unix_time_ns();
  const auto machine1 = machine_jiffies();
  for (const auto& [name, pid] : pids)
    r.cpu_percent[name] = 100.0 * (rgbd::bench::cpu_seconds(pid) - cpu0[name]) / duration_s;
  double planners_cpu1 = 0.0;
  for (auto& w : workers) planners_cpu1 += rgbd::bench::cpu_seconds(w->pid());
  r.planners_cpu_s = planners_cpu1 - planners_cpu0;
  r.cpu_percent["planners (all)"] = 100.0 * r.planners_cpu_s / duration_s;
  r.machine_busy_percent = 100.0 * static_cast<double>(machine1.first - machine0.first) /
                           static_cast<double>(machine1.second - machine0.second);
  r.load_after = rgbd::bench::load_average();
  r.window_s = static_cast<double>(t1_ns - t0_ns) * 1e-9;
  std::this_thread::sleep_for(1500ms);  // the last status inside the window arrives
  r.slam_fps = watcher->frames_out_rate("slam_server", t0_ns, t1_ns, &r.slam_frames);
  r.map_kf_per_s = watcher->frames_out_rate("map_server", t0_ns, t1_ns, &r.map_keyframes);

  for (size_t i = 0; i < workers.size(); ++i) {
    const int rc = workers[i]->wait(std::chrono::milliseconds(30000));
    WorkerResult w = read_worker(outs[i]);
    if (rc != 0 || !w.ok) {
      std::fprintf(stderr, "planner %zu failed (exit %d):\n%s\n", i, rc,
                   workers[i]->output().c_str());
      continue;
    }
    ++r.workers_ok;
    for (const auto& [k, v] : w.counters) r.counters[k] += v;
    for (auto& [type, v] : w.latency_ms)
      r.latency_ms[type].insert(r.latency_ms[type].end(), v.begin(), v.end());
    const std::string log = workers[i]->output();
    if (!log.empty()) std::fprintf(stderr, "planner %zu:\n%s", i, log.c_str());
  }
  agent.signal(SIGTERM);  // ends the stream cleanly: the server finishes and leaves
  const int agent_rc = agent.wait(120s);
  const int server_rc = server.wait(180s);
  if (auto m = watcher->latest("map_server")) r.map_keyframes_total = m->frames_out;
  mapper.signal(SIGTERM);
  mapper.wait(120s);
  const std::string map_log = mapper.output();
  if (const size_t p = map_log.find("DDS: "); p != std::string::npos)
    r.map_summary = map_log.substr(p, map_log.find('\n', p) - p);
  r.ok = agent_rc == 0 && server_rc == 0 && r.slam_fps > 0.0 && r.workers_ok == planners;
  if (!r.ok)
    std::fprintf(stderr, "case with %d planners failed (agent %d, server %d)\n", planners, agent_rc,
                 server_rc);
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  std::string dataset = std::string(RGBD_SOURCE_DIR) + "/../shared/data/rgbd_dataset_freiburg1_xyz";
  int planners = 8;
  int clients_per_process = 1;
  double rate = 0.0;
  int points = 64;
  double duration_s = 60.0;
  int warmup_frames = 60;
  std::string pace = "reliable";
  std::string worker_args;
  uint32_t domain = 220;
  int repetitions = 1;
  bool keep = false;
  CLI::App app{
      "planner_load_benchmark: N planner processes querying map_server at full speed during a "
      "mapping run, against the same run without planners"};
  app.add_option("--dataset", dataset, "TUM folder, recorded once and looped")
      ->capture_default_str();
  app.add_option("--planners", planners, "planner processes of the loaded case")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--clients-per-process", clients_per_process,
                 "planner clients in each planner process, each on its own thread")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  app.add_option("--rate", rate,
                 "queries per second of each client (paced mode); 0: as fast as replies come")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--points", points, "points per points query")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  app.add_option("--duration", duration_s, "seconds of querying (the measured window)")
      ->capture_default_str();
  app.add_option("--warmup-frames", warmup_frames, "frames mapped before the window opens")
      ->capture_default_str();
  app.add_option("--pace", pace, "agent pace: reliable (throughput) or recorded (30 Hz)")
      ->check(CLI::IsMember({"reliable", "recorded"}))
      ->capture_default_str();
  app.add_option("--worker-args", worker_args,
                 "more planner_worker options, e.g. \"--mix points,box --timeout-ms 2000\"");
  app.add_option("--domain", domain, "DDS domain id of the first case (the next +1)")
      ->capture_default_str();
  app.add_option("--repetitions", repetitions, "runs of each case, alternating")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_flag("--keep-logs", keep, "keep the temporary folder with every process's log");
  CLI11_PARSE(app, argc, argv);
  if (!fs::is_directory(dataset)) {
    std::fprintf(stderr, "planner_load_benchmark: no dataset at %s\n", dataset.c_str());
    return 2;
  }
  const fs::path dir = fs::temp_directory_path() / ("planner_load_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string recording = (dir / "fr1.rgbdrec").string();
  if (std::string failed = rgbd::bench::record_dataset(kBin, kXml, dataset, recording, domain + 9,
                                                       (dir / "record.log").string());
      !failed.empty()) {
    std::fprintf(stderr, "%s\n", failed.c_str());
    return 1;
  }
  const std::string all_worker_args =
      "--rate " + std::to_string(rate) + " --points " + std::to_string(points) + " " + worker_args;
  const int clients = planners * clients_per_process;
  std::printf(
      "planner_load_benchmark: %d planner processes x %d clients x %.0f s, each client %s, "
      "%d points per points query, agent pace %s, looping %s\n",
      planners, clients_per_process, duration_s,
      rate > 0.0 ? (std::to_string(rate) + " queries/s").c_str() : "at full speed", points,
      pace.c_str(), dataset.c_str());
  // Alternating cases, so that a change in the other users' load on the
  // shared machine hits both alike.
  std::vector<CaseResult> runs[2];
  uint32_t next_domain = domain;
  for (int rep = 0; rep < repetitions; ++rep) {
    for (int c = 0; c < 2; ++c) {
      const int n = c == 0 ? 0 : planners;
      std::fprintf(stderr, "repetition %d: %d planners ...\n", rep + 1, n);
      CaseResult r = run_case(n, clients_per_process, recording, pace, duration_s, warmup_frames,
                              all_worker_args, next_domain++, dir);
      if (!r.ok) return 1;
      std::fprintf(stderr, "  %.2f frames/s, %.3f keyframes/s\n", r.slam_fps, r.map_kf_per_s);
      runs[c].push_back(std::move(r));
    }
  }
  // Replies and latencies of every loaded repetition together.
  CaseResult load = runs[1].front();
  for (size_t i = 1; i < runs[1].size(); ++i) {
    const CaseResult& r = runs[1][i];
    load.window_s += r.window_s;
    for (const auto& [k, v] : r.counters) load.counters[k] += v;
    for (const auto& [type, v] : r.latency_ms)
      load.latency_ms[type].insert(load.latency_ms[type].end(), v.begin(), v.end());
    load.map_summary += "\n  map_server: " + r.map_summary;
  }
  std::printf("\nreplies (%d clients in %d processes, %.1f s in all):\n", clients, planners,
              load.window_s);
  auto count = [&](const char* k) {
    auto it = load.counters.find(k);
    return static_cast<unsigned long long>(it == load.counters.end() ? 0 : it->second);
  };
  std::printf(
      "  requests %llu, replies %llu, answered %llu; lost (timeouts) %llu; wrong %llu "
      "(type mismatches %llu, refused %llu); stray replies %llu\n",
      count("requests"), count("replies"), count("answered"), count("timeouts"), count("wrong"),
      count("mismatched"), count("refused"), count("stray"));
  std::printf("  map_server: %s\n", load.map_summary.c_str());
  double planners_cpu_s = 0.0;
  for (const CaseResult& r : runs[1]) planners_cpu_s += r.planners_cpu_s;
  std::printf(
      "  planner CPU per reply (client side, every planner process): %.3f ms\n",
      count("replies") ? 1e3 * planners_cpu_s / static_cast<double>(count("replies")) : 0.0);
  std::printf("\n%-10s %9s %10s %9s %9s %9s %9s\n", "query", "replies", "replies/s", "p50 ms",
              "p90 ms", "p99 ms", "max ms");
  std::vector<double> all;
  for (const char* type : kTypes) {
    auto it = load.latency_ms.find(type);
    if (it == load.latency_ms.end()) continue;
    const auto& v = it->second;
    all.insert(all.end(), v.begin(), v.end());
    std::printf("%-10s %9zu %10.0f %9.3f %9.3f %9.3f %9.3f\n", type, v.size(),
                static_cast<double>(v.size()) / load.window_s, rgbd::bench::percentile(v, 0.5),
                rgbd::bench::percentile(v, 0.9), rgbd::bench::percentile(v, 0.99),
                rgbd::bench::percentile(v, 1.0));
  }
  std::printf("%-10s %9zu %10.0f %9.3f %9.3f %9.3f %9.3f\n", "all", all.size(),
              static_cast<double>(all.size()) / load.window_s, rgbd::bench::percentile(all, 0.5),
              rgbd::bench::percentile(all, 0.9), rgbd::bench::percentile(all, 0.99),
              rgbd::bench::percentile(all, 1.0));

  std::vector<double> base_fps;
  for (const CaseResult& r : runs[0]) base_fps.push_back(r.slam_fps);
  const double base = rgbd::bench::median(base_fps);
  std::printf("\n%-4s %-9s %14s %8s %16s %16s %12s\n", "rep", "planners", "slam frames/s", "ratio",
              "map keyframes/s", "keyframes", "load 1 min");
  for (int rep = 0; rep < repetitions; ++rep) {
    for (int c = 0; c < 2; ++c) {
      const CaseResult& r = runs[c][static_cast<size_t>(rep)];
      std::printf("%-4d %-9d %14.2f %8.3f %16.3f %7llu (%6llu) %5.2f-%.2f\n", rep + 1,
                  c == 0 ? 0 : planners, r.slam_fps, r.slam_fps / base, r.map_kf_per_s,
                  static_cast<unsigned long long>(r.map_keyframes),
                  static_cast<unsigned long long>(r.map_keyframes_total), r.load_before,
                  r.load_after);
    }
  }
  std::vector<double> load_fps;
  for (const CaseResult& r : runs[1]) load_fps.push_back(r.slam_fps);
  std::printf(
      "  keyframes: integrated in the window (in the whole run); median slam frames/s: %.2f with "
      "0, %.2f with %d planners, ratio %.3f\n",
      base, rgbd::bench::median(load_fps), planners, rgbd::bench::median(load_fps) / base);
  std::printf("\nCPU over the window, %% of one core (%ld cores):\n",
              ::sysconf(_SC_NPROCESSORS_ONLN));
  for (int rep = 0; rep < repetitions; ++rep) {
    for (int c = 0; c < 2; ++c) {
      const CaseResult& r = runs[c][static_cast<size_t>(rep)];
      std::printf("  rep %d, %d planners:", rep + 1, c == 0 ? 0 : planners);
      for (const auto& [name, pct] : r.cpu_percent) {
        if (c == 0 && name == "planners (all)") continue;
        std::printf("  %s %.0f", name.c_str(), pct);
      }
      std::printf("; machine busy %.0f %% of all cores\n", r.machine_busy_percent);
    }
  }
  if (keep) {
    std::printf("logs in %s\n", dir.c_str());
  } else {
    fs::remove_all(dir);
  }
  const bool clean = count("timeouts") == 0 && count("wrong") == 0 && count("mismatched") == 0 &&
                     count("stray") == 0;
  return clean ? 0 : 1;
}
