// Queries against a map whose worker is busy: they must not wait for it.
// Serial: it measures latencies.
#include <algorithm>
#include <chrono>
#include <cstdio>

#include <gtest/gtest.h>

#include "map_test_scene.hpp"

namespace rgbd::map {
namespace {

using Clock = std::chrono::steady_clock;
using test::desk_scene;

double ms_since(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

struct Latencies {
  std::vector<double> ms;
  double max() const { return ms.empty() ? 0.0 : *std::max_element(ms.begin(), ms.end()); }
  double percentile(double p) const {
    if (ms.empty()) return 0.0;
    std::vector<double> v = ms;
    const size_t i = std::min(v.size() - 1, static_cast<size_t>(p * v.size()));
    std::nth_element(v.begin(), v.begin() + static_cast<long>(i), v.end());
    return v[i];
  }
};

TEST(MapConcurrency, QueriesAnswerWhileTheWorkerIntegratesAndReintegrates) {
  const auto& scene = desk_scene();
  // Slow integration on purpose (every pixel, no discretization) so that the
  // work lasts long enough to measure the queries against.
  MapConfig config = test::test_config();
  config.sensor.pixel_step = 1;
  config.tree.discretize = false;
  const size_t n = 4;
  OccupancyMap map(config);
  PointsQuery q;
  q.points = test::surface_points(0, 37);

  // Live integration: the versions step up while queries keep answering.
  for (size_t k = 0; k < n; ++k) ASSERT_TRUE(map.insert_keyframe(scene.keyframes[k]).ok());
  Latencies live;
  uint64_t last_version = 0;
  size_t versions_seen = 0;
  const auto start = Clock::now();
  while (map.version().map_version < n) {
    const auto t0 = Clock::now();
    auto answer = map.query_points(q);
    live.ms.push_back(ms_since(t0));
    ASSERT_TRUE(answer.ok());
    ASSERT_GE(answer->version.map_version, last_version);  // versions only go up
    versions_seen += answer->version.map_version != last_version;
    last_version = answer->version.map_version;
    ASSERT_LT(ms_since(start), 30000.0);
  }
  ASSERT_TRUE(map.wait_idle());
  const double integration_ms = map.stats().mean_integration_ms;

  // Re-integration of every keyframe after a graph moved them all.
  GraphRecord g;
  g.version = 1;
  for (size_t k = 0; k < n; ++k)
    g.keyframes.push_back({scene.keyframes[k].id, 0,
                           test::translated(scene.keyframes[k].T_world_cam, {0.05, 0.0, 0.0})});
  const uint64_t before = map.version().map_version;
  ASSERT_TRUE(map.apply_graph(g).ok());
  Latencies during;
  const auto rebuild_start = Clock::now();
  for (;;) {
    const auto t0 = Clock::now();
    auto answer = map.query_points(q);
    const double ms = ms_since(t0);
    ASSERT_TRUE(answer.ok());
    if (answer->version.map_version != before) break;
    EXPECT_EQ(answer->version.graph_version, 0u);  // the old tree until the swap
    during.ms.push_back(ms);
    ASSERT_LT(ms_since(rebuild_start), 30000.0);
  }
  ASSERT_TRUE(map.wait_idle());
  const MapStats s = map.stats();
  EXPECT_EQ(s.reintegrations_completed, 1u);
  EXPECT_EQ(s.version.graph_version, 1u);
  EXPECT_EQ(s.version.map_version, before + 1);

  std::printf(
      "integration %.0f ms/keyframe: %zu queries, p99 %.2f ms, max %.2f ms, %zu versions seen\n"
      "re-integration %.0f ms: %zu queries, p99 %.2f ms, max %.2f ms\n",
      integration_ms, live.ms.size(), live.percentile(0.99), live.max(), versions_seen,
      s.last_reintegration_ms, during.ms.size(), during.percentile(0.99), during.max());
  // A query that waited for the worker would take about as long as the work
  // itself; the bounds leave room for a loaded machine's scheduling.
  ASSERT_GT(s.last_reintegration_ms, 100.0) << "too fast to tell";
  EXPECT_GE(versions_seen, 2u);
  EXPECT_LT(live.percentile(0.99), integration_ms / 10.0);
  EXPECT_LT(live.max(), integration_ms);
  EXPECT_GT(during.ms.size(), 20u);
  EXPECT_LT(during.percentile(0.99), s.last_reintegration_ms / 20.0);
  EXPECT_LT(during.max(), s.last_reintegration_ms / 2.0);
}

}  // namespace
}  // namespace rgbd::map
