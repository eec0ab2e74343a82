#include "slam_server/core/graph_optimizer.hpp"

#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <set>
#include <sstream>

#include <ceres/loss_function.h>
#include <ceres/manifold.h>
#include <ceres/ordered_groups.h>
#include <ceres/problem.h>
#include <ceres/product_manifold.h>
#include <ceres/solver.h>

#include "slam_server/core/feature_cost.hpp"
#include "slam_server/core/pose_block.hpp"
#include "slam_server/core/pose_constraint_cost.hpp"

namespace rgbd::slam {

std::string to_string(LinearSolver solver) {
  switch (solver) {
    case LinearSolver::kSparseSchur:
      return "sparse_schur";
    case LinearSolver::kSparseNormalCholesky:
      return "sparse_normal_cholesky";
  }
  return "unknown";
}

Result<LinearSolver> parse_linear_solver(const std::string& name) {
  if (name == "sparse_schur") return LinearSolver::kSparseSchur;
  if (name == "sparse_normal_cholesky") return LinearSolver::kSparseNormalCholesky;
  return Result<LinearSolver>::failure("unknown linear solver '" + name +
                                       "' (sparse_schur, sparse_normal_cholesky)");
}

void OptimizerConfig::load(ConfigReader& reader) {
  reader.read("max_iterations", max_iterations);
  reader.read("robust_loss_scale", robust_loss_scale);
  reader.read("robust_pose_constraints", robust_pose_constraints);
  reader.read("num_threads", num_threads);
  std::string solver_name = rgbd::slam::to_string(linear_solver);
  reader.read("linear_solver", solver_name);
  reader.read("dense_schur_max_keyframes", dense_schur_max_keyframes);
  reader.read("max_solver_time_s", max_solver_time_s);
  reader.read("function_tolerance", function_tolerance);

  const Result<LinearSolver> solver = parse_linear_solver(solver_name);
  reader.require(solver.ok(), "linear_solver", "sparse_schur or sparse_normal_cholesky");
  if (solver) linear_solver = *solver;
  reader.require(max_iterations >= 1 && max_iterations <= 10000, "max_iterations", "in [1, 10000]");
  reader.require(
      std::isfinite(robust_loss_scale) && robust_loss_scale >= 0.0 && robust_loss_scale <= 1000.0,
      "robust_loss_scale", "in [0, 1000] (0 disables the Cauchy loss)");
  reader.require(num_threads >= 1 && num_threads <= 64, "num_threads", "in [1, 64]");
  reader.require(dense_schur_max_keyframes >= 0 && dense_schur_max_keyframes <= 1000,
                 "dense_schur_max_keyframes", "in [0, 1000] (0: always sparse)");
  reader.require(max_solver_time_s > 0.0 && max_solver_time_s <= 3600.0, "max_solver_time_s",
                 "in (0, 3600]");
  reader.require(function_tolerance > 0.0 && function_tolerance < 1.0, "function_tolerance",
                 "in (0, 1)");
  reader.reject_unknown_keys();
}

std::string OptimizerConfig::to_string() const {
  std::ostringstream out;
  out << "max_iterations=" << max_iterations << " robust_loss_scale=" << robust_loss_scale
      << " robust_pose_constraints=" << (robust_pose_constraints ? "true" : "false")
      << " num_threads=" << num_threads << " linear_solver=" << rgbd::slam::to_string(linear_solver)
      << " dense_schur_max_keyframes=" << dense_schur_max_keyframes
      << " max_solver_time_s=" << max_solver_time_s << " function_tolerance=" << function_tolerance;
  return out.str();
}

namespace {

using PoseManifold =
    ceres::ProductManifold<ceres::EigenQuaternionManifold, ceres::EuclideanManifold<3>>;

double elapsed_ms(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

// Measurements whose keyframes and feature exist, and how many each feature
// has: a feature seen once only fits itself to that one measurement and adds
// unknowns without constraining any pose, so it stays out of the problem.
struct UsableMeasurements {
  std::map<FeatureId, int> count;
  std::vector<const FeatureMeasurement*> measurements;
};

UsableMeasurements usable_measurements(const PoseGraph& graph, OptimizationSummary& out) {
  UsableMeasurements usable;
  usable.measurements.reserve(graph.measurements.size());
  for (const FeatureMeasurement& m : graph.measurements) {
    const auto feature = graph.features.find(m.feature);
    if (feature == graph.features.end() || !graph.keyframes.count(m.keyframe) ||
        !graph.keyframes.count(feature->second.anchor)) {
      ++out.skipped_edges;
      continue;
    }
    usable.measurements.push_back(&m);
    ++usable.count[m.feature];
  }
  return usable;
}

// The Ceres problem of eq. (1) over a graph: pose and feature blocks made as
// residuals need them, the gauge, the solver's options, and the write-back.
class GraphProblem {
 public:
  GraphProblem(PoseGraph& graph, const OptimizerConfig& config)
      : graph_(graph), config_(config), problem_(problem_options()) {
    if (config.robust_loss_scale > 0.0)
      loss_ = std::make_unique<ceres::CauchyLoss>(config.robust_loss_scale);
  }

  void add_measurements(const UsableMeasurements& usable, OptimizationSummary& out) {
    for (const FeatureMeasurement* m : usable.measurements) {
      if (usable.count.at(m->feature) < 2) continue;
      const GraphFeature& feature = graph_.features.at(m->feature);
      if (m->keyframe == feature.anchor) {
        problem_.AddResidualBlock(make_anchor_feature_cost(m->p_kf, m->information), loss_.get(),
                                  feature_block(m->feature));
      } else {
        problem_.AddResidualBlock(make_feature_cost(m->p_kf, m->information), loss_.get(),
                                  pose_block(m->keyframe), pose_block(feature.anchor),
                                  feature_block(m->feature));
      }
    }
    for (const auto& [id, count] : usable.count)
      if (count < 2) ++out.skipped_features;
    out.skipped_features += static_cast<int>(graph_.features.size() - usable.count.size());
  }

  void add_pose_constraints(OptimizationSummary& out) {
    ceres::LossFunction* pose_loss = config_.robust_pose_constraints ? loss_.get() : nullptr;
    for (const PoseConstraint& c : graph_.pose_constraints) {
      if (c.from == c.to || !graph_.keyframes.count(c.from) || !graph_.keyframes.count(c.to)) {
        ++out.skipped_edges;
        continue;
      }
      problem_.AddResidualBlock(make_pose_constraint_cost(c.T_from_to, c.information), pose_loss,
                                pose_block(c.from), pose_block(c.to));
    }
    out.keyframes = static_cast<int>(pose_blocks_.size());
    out.features = static_cast<int>(feature_blocks_.size());
    out.residual_blocks = problem_.NumResidualBlocks();
    out.residuals = problem_.NumResiduals();
  }

  // The gauge: fixed keyframes, or else the smallest id in the problem.
  void fix_gauge(OptimizationSummary& out) {
    for (auto& [id, block] : pose_blocks_)
      if (graph_.keyframes.at(id).fixed) constant_.insert(id);
    if (constant_.empty() && !pose_blocks_.empty()) constant_.insert(pose_blocks_.begin()->first);
    for (KeyframeId id : constant_) problem_.SetParameterBlockConstant(pose_blocks_.at(id).data());
    out.fixed_keyframes = static_cast<int>(constant_.size());
  }

  ceres::Solver::Options solver_options() {
    ceres::Solver::Options options;
    options.max_num_iterations = config_.max_iterations;
    options.max_solver_time_in_seconds = config_.max_solver_time_s;
    options.num_threads = config_.num_threads;
    options.function_tolerance = config_.function_tolerance;
    options.logging_type = ceres::SILENT;
    options.minimizer_progress_to_stdout = false;
    const bool schur =
        config_.linear_solver == LinearSolver::kSparseSchur && !feature_blocks_.empty();
    if (!schur) {
      options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
      return options;
    }
    // A few dozen keyframes make a reduced system of a few hundred unknowns,
    // cheaper to factor densely than to assemble as a sparse matrix.
    const bool dense = static_cast<int>(pose_blocks_.size()) <= config_.dense_schur_max_keyframes;
    options.linear_solver_type = dense ? ceres::DENSE_SCHUR : ceres::SPARSE_SCHUR;
    // Features first: eliminating them leaves the small reduced camera system.
    auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
    for (auto& [id, p] : feature_blocks_) ordering->AddElementToGroup(p.data(), 0);
    for (auto& [id, block] : pose_blocks_) ordering->AddElementToGroup(block.data(), 1);
    options.linear_solver_ordering = ordering;
    return options;
  }

  ceres::Problem& problem() { return problem_; }

  // The solved values back into the graph (the gauge's poses stay).
  void write_back() {
    for (const auto& [id, block] : pose_blocks_) {
      if (!constant_.count(id)) graph_.keyframes.at(id).T_world_kf = from_pose_block(block);
    }
    for (const auto& [id, p] : feature_blocks_) graph_.features.at(id).p_anchor = p;
  }

 private:
  static ceres::Problem::Options problem_options() {
    ceres::Problem::Options options;
    options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    return options;
  }

  double* pose_block(KeyframeId id) {
    auto [it, inserted] = pose_blocks_.try_emplace(id);
    if (inserted) {
      it->second = to_pose_block(graph_.keyframes.at(id).T_world_kf);
      problem_.AddParameterBlock(it->second.data(), kPoseBlockSize, &pose_manifold_);
    }
    return it->second.data();
  }

  double* feature_block(FeatureId id) {
    auto [it, inserted] = feature_blocks_.try_emplace(id);
    if (inserted) {
      it->second = graph_.features.at(id).p_anchor;
      problem_.AddParameterBlock(it->second.data(), 3);
    }
    return it->second.data();
  }

  PoseGraph& graph_;
  const OptimizerConfig& config_;
  // Parameter blocks live in std::map nodes, whose addresses never move.
  std::map<KeyframeId, PoseBlock> pose_blocks_;
  std::map<FeatureId, Eigen::Vector3d> feature_blocks_;
  std::set<KeyframeId> constant_;
  // Before the problem, which holds raw pointers to both.
  PoseManifold pose_manifold_;
  std::unique_ptr<ceres::LossFunction> loss_;
  ceres::Problem problem_;
};

}  // namespace

Result<OptimizationSummary> optimize_graph(PoseGraph& graph, const OptimizerConfig& config) {
  const auto start = std::chrono::steady_clock::now();
  OptimizationSummary out;
  const UsableMeasurements usable = usable_measurements(graph, out);
  GraphProblem problem(graph, config);
  problem.add_measurements(usable, out);
  problem.add_pose_constraints(out);
  if (out.residual_blocks == 0) {
    out.converged = true;
    out.message = "nothing to optimize";
    out.solve_ms = elapsed_ms(start);
    return out;
  }
  problem.fix_gauge(out);
  const ceres::Solver::Options options = problem.solver_options();
  std::string why;
  if (!options.IsValid(&why))
    return Result<OptimizationSummary>::failure("invalid solver options: " + why);

  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem.problem(), &summary);
  out.iterations = summary.num_successful_steps + summary.num_unsuccessful_steps;
  out.initial_cost = summary.initial_cost;
  out.final_cost = summary.final_cost;
  out.converged = summary.termination_type == ceres::CONVERGENCE;
  out.message = summary.message;
  if (!summary.IsSolutionUsable())
    return Result<OptimizationSummary>::failure("solver failed: " + summary.message);
  problem.write_back();
  out.solve_ms = elapsed_ms(start);
  return out;
}

}  // namespace rgbd::slam
