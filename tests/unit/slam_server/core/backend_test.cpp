// The Backend in sequential and threaded mode: buffering during a solve,
// snapshot versions, agreement of the modes, rejection of bad updates, config.

#include <atomic>
#include <chrono>
#include <future>
#include <mutex>
#include <thread>

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include "slam_server/core/backend.hpp"
#include "synthetic_world.hpp"

namespace rgbd::slam {
namespace {

struct Data {
  testing::WorldSpec spec;
  testing::SyntheticWorld world;
  std::vector<KeyframeUpdate> updates;
};

Data make_data() {
  Data d;
  d.world = testing::make_world(d.spec);
  d.updates = testing::make_updates(d.world, d.spec, testing::NoiseSpec{});
  return d;
}

BackendConfig test_config(bool threaded) {
  BackendConfig config;
  config.threaded = threaded;
  config.optimizer.max_iterations = 10;
  config.final_iterations = 100;
  return config;
}

size_t count_features(const std::vector<KeyframeUpdate>& updates) {
  size_t n = 0;
  for (const auto& u : updates) n += u.new_features.size();
  return n;
}

TEST(Backend, SequentialSolvesInSubmitAndConverges) {
  const Data d = make_data();
  Backend backend(test_config(false));
  EXPECT_EQ(backend.latest()->version, 0u);
  uint64_t last_version = 0;
  for (const auto& u : d.updates) {
    ASSERT_TRUE(backend.submit(u).ok());
    const auto snapshot = backend.latest();
    EXPECT_EQ(snapshot->version, last_version + 1);  // one solve per submit
    EXPECT_EQ(snapshot->T_world_kf.size(), u.keyframe.id + 1u);
    last_version = snapshot->version;
  }
  ASSERT_TRUE(backend.finish().ok());
  const auto final_snapshot = backend.latest();
  EXPECT_EQ(final_snapshot->version, last_version + 1);
  const auto errors = testing::pose_errors(final_snapshot->T_world_kf, d.world.T_world_kf);
  EXPECT_LE(errors.max_translation_m, 0.005);
  EXPECT_LE(errors.max_rotation_deg, 0.2);
  EXPECT_EQ(final_snapshot->p_world.size(), count_features(d.updates));

  const BackendStats stats = backend.stats();
  EXPECT_EQ(stats.submitted, d.updates.size());
  EXPECT_EQ(stats.solves, d.updates.size() + 1);
  EXPECT_EQ(stats.failed_solves, 0u);
  EXPECT_EQ(stats.keyframes, d.updates.size());
  EXPECT_EQ(stats.features, count_features(d.updates));
  EXPECT_GT(stats.measurements, 0u);
  EXPECT_GT(stats.total_solve_ms, 0.0);
  EXPECT_EQ(stats.snapshot_version, final_snapshot->version);
  std::printf("sequential: %llu solves, %.1f ms in total, last %.1f ms\n",
              static_cast<unsigned long long>(stats.solves), stats.total_solve_ms,
              stats.last_solve_ms);
}

TEST(Backend, ThreadedBuffersSubmissionsThatArriveDuringASolve) {
  const Data d = make_data();
  std::promise<void> release;
  std::shared_future<void> released = release.get_future().share();
  std::mutex versions_mutex;
  std::vector<uint64_t> versions;
  std::vector<size_t> keyframe_counts;
  std::atomic<bool> first{true};
  // The first publish blocks the worker, inside its solve cycle, until every
  // other update has been submitted: they all arrive while it is busy.
  Backend backend(test_config(true), [&](const std::shared_ptr<const MapSnapshot>& s) {
    {
      std::lock_guard<std::mutex> lock(versions_mutex);
      versions.push_back(s->version);
      keyframe_counts.push_back(s->T_world_kf.size());
    }
    if (first.exchange(false)) released.wait();
  });

  ASSERT_TRUE(backend.submit(d.updates[0]).ok());
  // Wait until the worker sits in the callback of its first solve.
  for (int i = 0; i < 2000 && backend.stats().solves == 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  ASSERT_EQ(backend.stats().solves, 1u);
  for (size_t i = 1; i < d.updates.size(); ++i) ASSERT_TRUE(backend.submit(d.updates[i]).ok());
  // They are pending, not yet merged: the graph holds only the first keyframe.
  EXPECT_EQ(backend.graph().keyframes.size(), 1u);
  EXPECT_EQ(backend.latest()->T_world_kf.size(), 1u);
  release.set_value();

  // latest() from another thread while the worker runs.
  uint64_t seen = 0;
  for (int i = 0; i < 50; ++i) {
    const uint64_t v = backend.latest()->version;
    EXPECT_GE(v, seen);
    seen = v;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_TRUE(backend.finish().ok());
  EXPECT_TRUE(backend.finish().ok());  // idempotent

  const auto snapshot = backend.latest();
  EXPECT_EQ(snapshot->T_world_kf.size(), d.updates.size());
  EXPECT_EQ(snapshot->p_world.size(), count_features(d.updates));
  const PoseGraph graph = backend.graph();
  size_t measurements = 0;
  for (const auto& u : d.updates) measurements += u.measurements.size();
  EXPECT_EQ(graph.measurements.size(), measurements);

  std::lock_guard<std::mutex> lock(versions_mutex);
  ASSERT_GE(versions.size(), 2u);
  for (size_t i = 1; i < versions.size(); ++i) EXPECT_EQ(versions[i], versions[i - 1] + 1);
  EXPECT_EQ(versions.back(), snapshot->version);
  EXPECT_EQ(keyframe_counts.front(), 1u);
  EXPECT_EQ(keyframe_counts.back(), d.updates.size());
  const auto errors = testing::pose_errors(snapshot->T_world_kf, d.world.T_world_kf);
  EXPECT_LE(errors.max_translation_m, 0.005);
  EXPECT_LE(errors.max_rotation_deg, 0.2);
}

TEST(Backend, ThreadedAndSequentialAgreeAfterFinish) {
  const Data d = make_data();
  Backend sequential(test_config(false));
  Backend threaded(test_config(true));
  for (const auto& u : d.updates) {
    ASSERT_TRUE(sequential.submit(u).ok());
    ASSERT_TRUE(threaded.submit(u).ok());
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ASSERT_TRUE(sequential.finish().ok());
  ASSERT_TRUE(threaded.finish().ok());
  const auto a = sequential.latest();
  const auto b = threaded.latest();
  ASSERT_EQ(a->T_world_kf.size(), b->T_world_kf.size());
  for (const auto& [id, T] : a->T_world_kf) {
    const Pose& U = b->T_world_kf.at(id);
    EXPECT_LT((T.translation() - U.translation()).norm(), 1e-4) << "keyframe " << id;
    EXPECT_LT(testing::rotation_deg(T.rotation().transpose() * U.rotation()), 0.005);
  }
  std::printf("threaded: %llu solves (%llu submitted), %.1f ms in total\n",
              static_cast<unsigned long long>(threaded.stats().solves),
              static_cast<unsigned long long>(threaded.stats().submitted),
              threaded.stats().total_solve_ms);
}

TEST(Backend, RejectsInconsistentUpdates) {
  const Data d = make_data();
  Backend backend(test_config(false));
  ASSERT_TRUE(backend.submit(d.updates[0]).ok());
  EXPECT_FALSE(backend.submit(d.updates[0]).ok());  // keyframe id taken

  KeyframeUpdate unknown_feature = d.updates[1];
  unknown_feature.measurements.push_back(
      {1, 100000, Eigen::Vector3d(0, 0, 1), Eigen::Matrix3d::Identity()});
  EXPECT_FALSE(backend.submit(unknown_feature).ok());

  KeyframeUpdate bad_constraint = d.updates[1];
  bad_constraint.pose_constraints.push_back({1, 42, Pose::Identity(), Matrix6d::Identity()});
  EXPECT_FALSE(backend.submit(bad_constraint).ok());

  KeyframeUpdate not_finite = d.updates[1];
  not_finite.keyframe.T_world_kf.translation().x() = std::nan("");
  EXPECT_FALSE(backend.submit(not_finite).ok());

  // A rejected update left no trace: the good one is still accepted.
  KeyframeUpdate good = d.updates[1];
  good.pose_constraints.push_back(
      {0, 1, d.world.T_world_kf[0].inverse() * d.world.T_world_kf[1], Matrix6d::Identity() * 1e4});
  EXPECT_TRUE(backend.submit(good).ok());
  EXPECT_EQ(backend.stats().rejected, 4u);
  EXPECT_EQ(backend.stats().pose_constraints, 1u);

  ASSERT_TRUE(backend.finish().ok());
  EXPECT_FALSE(backend.submit(d.updates[2]).ok());  // after finish
}

// A loop from the loop closer's thread: between known keyframes of known
// features, merged after the keyframes and counted in the snapshots.
TEST(Backend, TakesLoopsBetweenKnownKeyframesAndCountsThemInTheSnapshot) {
  for (bool threaded : {false, true}) {
    const Data d = make_data();
    Backend backend(test_config(threaded));
    for (const auto& u : d.updates) ASSERT_TRUE(backend.submit(u).ok());
    const KeyframeId last = d.updates.back().keyframe.id;
    const GraphFeature& old_feature = d.updates[0].new_features.at(0);
    LoopConstraint loop;
    loop.keyframe = last;
    loop.loop_keyframe = 0;
    loop.measurements.push_back(
        {last, old_feature.id, d.world.T_world_kf[last].inverse() * d.world.p_world[old_feature.id],
         Eigen::Matrix3d::Identity() * 1e4});
    loop.edge = {0, last, d.world.T_world_kf[0].inverse() * d.world.T_world_kf[last],
                 Matrix6d::Identity() * 1e4};

    LoopConstraint unknown_keyframe = loop;
    unknown_keyframe.edge.to = 999;
    EXPECT_FALSE(backend.submit_loop(unknown_keyframe).ok());
    LoopConstraint unknown_feature = loop;
    unknown_feature.measurements[0].feature = 100000;
    EXPECT_FALSE(backend.submit_loop(unknown_feature).ok());
    LoopConstraint not_finite = loop;
    not_finite.edge.T_from_to.translation().x() = std::nan("");
    EXPECT_FALSE(backend.submit_loop(not_finite).ok());
    EXPECT_EQ(backend.stats().rejected, 3u);

    size_t measurements = 0;
    for (const auto& u : d.updates) measurements += u.measurements.size();
    ASSERT_TRUE(backend.submit_loop(loop).ok());
    ASSERT_TRUE(backend.finish().ok());
    EXPECT_EQ(backend.latest()->loops, 1u) << (threaded ? "threaded" : "sequential");
    EXPECT_EQ(backend.stats().loops, 1u);
    EXPECT_EQ(backend.graph().measurements.size(), measurements + 1);
    EXPECT_FALSE(backend.submit_loop(loop).ok());  // after finish
  }
}

TEST(Backend, DestructorFinishesAThreadedBackend) {
  const Data d = make_data();
  auto backend = std::make_unique<Backend>(test_config(true));
  for (const auto& u : d.updates) ASSERT_TRUE(backend->submit(u).ok());
  backend.reset();  // joins the worker; must neither hang nor crash
  SUCCEED();
}

TEST(BackendConfig, LoadsNestedSectionsAndValidates) {
  {
    std::vector<std::string> errors;
    ConfigReader reader(YAML::Load("{threaded: false, final_iterations: 30, "
                                   "optimizer: {max_iterations: 5}, "
                                   "depth_noise: {depth_sigma_at_1m: 0.002, pixel_sigma: 0.5}}"),
                        "backend", &errors);
    BackendConfig config;
    config.load(reader);
    ASSERT_TRUE(config_status(errors).ok()) << config_status(errors).error();
    EXPECT_FALSE(config.threaded);
    EXPECT_EQ(config.final_iterations, 30);
    EXPECT_EQ(config.optimizer.max_iterations, 5);
    EXPECT_EQ(config.depth_noise.depth_sigma_at_1m, 0.002);
    EXPECT_EQ(config.depth_noise.pixel_sigma, 0.5);
    EXPECT_NE(config.to_string().find("final_iterations=30"), std::string::npos);
  }
  {
    std::vector<std::string> errors;
    ConfigReader reader(YAML::Load("{final_iterations: -1, depth_noise: {pixel_sigma: 0}, "
                                   "optimizer: {num_threads: 0}, thraeded: true}"),
                        "backend", &errors);
    BackendConfig config;
    config.load(reader);
    ASSERT_EQ(errors.size(), 4u) << config_status(errors).error();
    const std::string message = config_status(errors).error();
    EXPECT_NE(message.find("backend.thraeded: unknown key"), std::string::npos) << message;
    EXPECT_NE(message.find("backend.depth_noise.pixel_sigma"), std::string::npos) << message;
    EXPECT_NE(message.find("backend.optimizer.num_threads"), std::string::npos) << message;
  }
  {
    // An empty section keeps every default.
    std::vector<std::string> errors;
    ConfigReader reader(YAML::Node(), "backend", &errors);
    BackendConfig config;
    config.load(reader);
    EXPECT_TRUE(errors.empty());
    EXPECT_TRUE(config.threaded);
  }
}

}  // namespace
}  // namespace rgbd::slam
