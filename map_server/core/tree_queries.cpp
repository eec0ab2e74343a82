#include "map_server/core/tree_queries.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>
#include <utility>
#include <vector>

namespace rgbd::map::detail {

namespace {

constexpr unsigned kTreeDepth = 16;

bool finite(const Eigen::Vector3d& v) {
  return v.allFinite();
}

std::string num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

std::string str(const Eigen::Vector3d& v) {
  std::ostringstream s;
  s << "(" << v.x() << ", " << v.y() << ", " << v.z() << ")";
  return s.str();
}

octomap::point3d to_point(const Eigen::Vector3d& v) {
  return octomap::point3d(static_cast<float>(v.x()), static_cast<float>(v.y()),
                          static_cast<float>(v.z()));
}

Eigen::Vector3d to_vector(const octomap::point3d& p) {
  return {p.x(), p.y(), p.z()};
}

// Key of a coordinate, or false outside the tree's extent (about +-32768
// voxels around the origin). OctoMap converts the scaled coordinate to int
// unchecked (undefined behaviour beyond about 2^31 voxels, 1e8 m at 5 cm:
// found by fuzz_map_request), so far-away coordinates are refused first.
bool key_of(const octomap::OcTree& tree, const Eigen::Vector3d& p, octomap::OcTreeKey& key) {
  const double outside = 2.0 * 32768.0 * tree.getResolution();  // twice the extent
  return finite(p) && p.cwiseAbs().maxCoeff() < outside &&
         tree.coordToKeyChecked(p.x(), p.y(), p.z(), key);
}

// Lower edge of voxel key k along one axis.
double voxel_low(const octomap::OcTree& tree, octomap::key_type k) {
  return tree.keyToCoord(k) - 0.5 * tree.getResolution();
}

// The finest-level keys a leaf covers along one axis, clipped to [lo, hi].
struct KeySpan {
  unsigned lo = 0;
  unsigned hi = 0;
  bool empty() const { return lo > hi; }
  uint64_t count() const { return empty() ? 0 : uint64_t{hi} - lo + 1; }
};

KeySpan leaf_span(const octomap::OcTreeKey& index_key, unsigned depth, int axis, unsigned lo,
                  unsigned hi) {
  const unsigned size = 1u << (kTreeDepth - depth);
  KeySpan s;
  s.lo = std::max<unsigned>(index_key[axis], lo);
  s.hi = std::min<unsigned>(index_key[axis] + size - 1, hi);
  return s;
}

// Key range of [min, max): the voxels whose interior meets the region.
bool region_keys(const octomap::OcTree& tree, const Eigen::Vector3d& min,
                 const Eigen::Vector3d& max, octomap::OcTreeKey& kmin, octomap::OcTreeKey& kmax) {
  // A max on a voxel boundary does not take in the voxel beyond it.
  const Eigen::Vector3d inner = max - Eigen::Vector3d::Constant(1e-9);
  return key_of(tree, min, kmin) && key_of(tree, inner.cwiseMax(min), kmax);
}

}  // namespace

Result<PointsAnswer> query_points(const octomap::OcTree& tree, const MapConfig::Limits& limits,
                                  const PointsQuery& query) {
  using R = Result<PointsAnswer>;
  if (query.points.empty()) return R::failure("points query: no points");
  if (query.points.size() > limits.max_points)
    return R::failure("points query: " + std::to_string(query.points.size()) +
                      " points, more than the limit of " + std::to_string(limits.max_points));
  for (size_t i = 0; i < query.points.size(); ++i)
    if (!finite(query.points[i]))
      return R::failure("points query: point " + std::to_string(i) + " is not finite");
  PointsAnswer answer;
  answer.points.resize(query.points.size());
  for (size_t i = 0; i < query.points.size(); ++i) {
    octomap::OcTreeKey key;
    if (!key_of(tree, query.points[i], key)) continue;  // outside the extent: unknown
    const octomap::OcTreeNode* node = tree.search(key);
    if (!node) continue;
    PointOccupancy& out = answer.points[i];
    out.probability = static_cast<float>(node->getOccupancy());
    out.state = tree.isNodeOccupied(node) ? Occupancy::kOccupied : Occupancy::kFree;
  }
  return answer;
}

Result<RayAnswer> cast_ray(const octomap::OcTree& tree, const MapConfig::Limits& limits,
                           const RayQuery& query) {
  using R = Result<RayAnswer>;
  if (!finite(query.origin)) return R::failure("ray query: origin is not finite");
  // stableNorm: the plain norm of a huge finite direction overflows to
  // infinity, and dividing by it would hand OctoMap a zero direction.
  const double direction_length = finite(query.direction) ? query.direction.stableNorm() : 0.0;
  if (!(direction_length > 1e-9))
    return R::failure("ray query: direction must be finite and non-zero");
  if (!std::isfinite(query.max_range_m))
    return R::failure("ray query: max_range_m must be finite (<= 0: the limit)");
  // Non-positive means "the map's limit", on the wire as in process.
  const double max_range = query.max_range_m > 0.0 ? query.max_range_m : limits.max_ray_range_m;
  if (max_range > limits.max_ray_range_m)
    return R::failure("ray query: max_range_m " + num(max_range) + " exceeds the limit of " +
                      num(limits.max_ray_range_m));
  const Eigen::Vector3d direction = query.direction / direction_length;
  // castRay walks one voxel past max range; keeping that inside the extent
  // avoids OctoMap's out-of-bounds warnings and aborts.
  const Eigen::Vector3d far_end =
      query.origin + direction * (max_range + 2.0 * tree.getResolution());
  octomap::OcTreeKey origin_key, far_key;
  if (!key_of(tree, query.origin, origin_key) || !key_of(tree, far_end, far_key))
    return R::failure("ray query: the ray leaves the map's extent");

  RayAnswer answer;
  if (!query.ignore_unknown && tree.search(origin_key) == nullptr) {
    answer.outcome = RayOutcome::kUnknown;
    answer.end = to_vector(tree.keyToCoord(origin_key));
    answer.distance_m = (answer.end - query.origin).norm();
    return answer;
  }
  octomap::point3d end;
  const bool hit = tree.castRay(to_point(query.origin), to_point(direction), end,
                                query.ignore_unknown, max_range);
  answer.end = to_vector(end);
  answer.distance_m = (answer.end - query.origin).norm();
  if (hit) {
    answer.outcome = RayOutcome::kHit;
  } else if (answer.distance_m <= max_range) {
    // castRay stops short of max range only at an unknown voxel.
    answer.outcome = RayOutcome::kUnknown;
  } else {
    answer.outcome = RayOutcome::kNoHit;
    answer.end = query.origin + direction * max_range;
    answer.distance_m = max_range;
  }
  return answer;
}

Result<BoxAnswer> query_box(const octomap::OcTree& tree, const MapConfig::Limits& limits,
                            const BoxQuery& query) {
  using R = Result<BoxAnswer>;
  if (!finite(query.min) || !finite(query.max)) return R::failure("box query: corners not finite");
  if (!(query.max.array() > query.min.array()).all())
    return R::failure("box query: max " + str(query.max) + " must exceed min " + str(query.min) +
                      " on every axis");
  if ((query.max - query.min).maxCoeff() > limits.max_region_extent_m)
    return R::failure("box query: an edge exceeds the limit of " + num(limits.max_region_extent_m) +
                      " m");
  if (query.max_centres > limits.max_box_centres)
    return R::failure("box query: max_centres " + std::to_string(query.max_centres) +
                      " exceeds the limit of " + std::to_string(limits.max_box_centres));
  octomap::OcTreeKey kmin, kmax;
  if (!region_keys(tree, query.min, query.max, kmin, kmax))
    return R::failure("box query: the box leaves the map's extent");

  BoxAnswer answer;
  uint64_t total = 1;
  for (int a = 0; a < 3; ++a) total *= uint64_t{kmax[a]} - kmin[a] + 1;
  const size_t cap = query.want_occupied_centres
                         ? (query.max_centres ? query.max_centres : limits.max_box_centres)
                         : 0;
  // Pruned leaves stand for up to 8^k voxels; count the part inside the box.
  for (auto it = tree.begin_leafs_bbx(kmin, kmax), end = tree.end_leafs_bbx(); it != end; ++it) {
    const octomap::OcTreeKey index = it.getIndexKey();
    const unsigned depth = it.getDepth();
    KeySpan span[3];
    uint64_t n = 1;
    for (int a = 0; a < 3; ++a) {
      span[a] = leaf_span(index, depth, a, kmin[a], kmax[a]);
      n *= span[a].count();
    }
    if (n == 0) continue;
    if (!tree.isNodeOccupied(*it)) {
      answer.free += n;
      continue;
    }
    answer.occupied += n;
    if (!query.want_occupied_centres || answer.centres_truncated) continue;
    for (unsigned x = span[0].lo; x <= span[0].hi && !answer.centres_truncated; ++x)
      for (unsigned y = span[1].lo; y <= span[1].hi && !answer.centres_truncated; ++y)
        for (unsigned z = span[2].lo; z <= span[2].hi; ++z) {
          if (answer.occupied_centres.size() >= cap) {
            answer.centres_truncated = true;
            break;
          }
          answer.occupied_centres.push_back(to_vector(tree.keyToCoord(octomap::OcTreeKey(
              static_cast<octomap::key_type>(x), static_cast<octomap::key_type>(y),
              static_cast<octomap::key_type>(z)))));
        }
  }
  answer.unknown = total - answer.occupied - answer.free;
  return answer;
}

namespace {

// Saturating, so that a huge cell of fine voxels reads as "at least this
// many" instead of wrapping round to a small count.
uint32_t add_saturated(uint32_t a, uint64_t b) {
  return static_cast<uint32_t>(std::min<uint64_t>(uint64_t{a} + b, UINT32_MAX));
}

// The grid of columns every column query (elevation, step height) is
// computed on: the same validation, limits and reasons (prefixed with
// `what`), the same cells.
Result<ElevationAnswer> column_grid(const octomap::OcTree& tree, const MapConfig::Limits& limits,
                                    const ElevationQuery& query, const std::string& what) {
  using R = Result<ElevationAnswer>;
  if (!query.min_xy.allFinite() || !query.max_xy.allFinite() || !std::isfinite(query.z_min) ||
      !std::isfinite(query.z_max))
    return R::failure(what + ": region not finite");
  if (!(query.max_xy.array() > query.min_xy.array()).all() || !(query.z_max > query.z_min))
    return R::failure(what + ": max must exceed min on x, y and z");
  if (!(std::isfinite(query.cell_size_m) && query.cell_size_m > 0.0))
    return R::failure(what + ": cell_size_m must be finite and > 0");
  const Eigen::Vector2d extent = query.max_xy - query.min_xy;
  if (std::max(extent.maxCoeff(), query.z_max - query.z_min) > limits.max_region_extent_m)
    return R::failure(what + ": an edge exceeds the limit of " + num(limits.max_region_extent_m) +
                      " m");
  // At least one cell each way, so that a region thinner than a cell (0
  // cells) cannot multiply a huge or infinite count by 0 past the limit.
  const double cols_d = std::max(1.0, std::ceil(extent.x() / query.cell_size_m - 1e-9));
  const double rows_d = std::max(1.0, std::ceil(extent.y() / query.cell_size_m - 1e-9));
  if (!(cols_d * rows_d <= static_cast<double>(limits.max_grid_cells))) {
    std::ostringstream reason;
    reason << what << ": " << cols_d << " x " << rows_d << " cells, more than the limit of "
           << limits.max_grid_cells;
    return R::failure(reason.str());
  }

  ElevationAnswer answer;
  answer.cols = static_cast<int>(cols_d);
  answer.rows = static_cast<int>(rows_d);
  answer.cell_size_m = query.cell_size_m;
  answer.origin_xy = query.min_xy + Eigen::Vector2d::Constant(0.5 * query.cell_size_m);  // a centre
  answer.cells.resize(static_cast<size_t>(answer.cols) * answer.rows);
  const Eigen::Vector3d lo(query.min_xy.x(), query.min_xy.y(), query.z_min);
  const Eigen::Vector3d hi(query.min_xy.x() + answer.cols * query.cell_size_m,
                           query.min_xy.y() + answer.rows * query.cell_size_m, query.z_max);
  octomap::OcTreeKey kmin, kmax;
  if (!region_keys(tree, lo, hi, kmin, kmax))
    return R::failure(what + ": the region leaves the map's extent");

  const double res = tree.getResolution();
  // The cells [a, b) meets along one axis. Clamped in double before the
  // conversion to int: in units of a tiny cell a leaf's edge outside the
  // grid is far beyond int (undefined behaviour: found by fuzz_map_request).
  // first == n or last == -1 leaves the range empty. A voxel edge on a cell
  // edge lands a rounding error to either side of it (0.15 / 0.05 is
  // 3.0000000000000004): a millionth of a cell is ignored, so that such a
  // voxel is not counted in the neighbouring cell too, unless the span is
  // itself that thin.
  const auto cell_range = [&](double a, double b, double origin, int n, int& first, int& last) {
    const double fa = (a - origin) / query.cell_size_m;
    const double fb = (b - origin) / query.cell_size_m;
    double f = std::floor(fa + 1e-6);
    double l = std::ceil(fb - 1e-6) - 1.0;
    if (f > l) {
      f = std::floor(fa);
      l = std::ceil(fb) - 1.0;
    }
    first = static_cast<int>(std::clamp(f, 0.0, static_cast<double>(n)));
    last = static_cast<int>(std::clamp(l, -1.0, static_cast<double>(n - 1)));
  };
  const auto low = [&](unsigned k) { return voxel_low(tree, static_cast<octomap::key_type>(k)); };
  // How many of a leaf's voxel columns fall into each of its cells along
  // one axis (index: cell - first); a voxel meeting two cells counts in both.
  const auto columns_per_cell = [&](const KeySpan& span, double origin, int n, int first,
                                    std::vector<uint32_t>& out) {
    const int last = first + static_cast<int>(out.size()) - 1;
    for (unsigned k = span.lo; k <= span.hi; ++k) {
      int f, l;
      cell_range(low(k), low(k) + res, origin, n, f, l);
      for (int c = std::max(f, first); c <= std::min(l, last); ++c)
        ++out[static_cast<size_t>(c - first)];
    }
  };
  // The key of each occupied cell's top layer: whether a leaf lies in it is
  // a comparison of keys, not of heights.
  std::vector<octomap::key_type> top_key(answer.cells.size(), 0);
  std::vector<uint32_t> per_col, per_row;
  for (auto it = tree.begin_leafs_bbx(kmin, kmax), end = tree.end_leafs_bbx(); it != end; ++it) {
    const octomap::OcTreeKey index = it.getIndexKey();
    const unsigned depth = it.getDepth();
    const KeySpan sx = leaf_span(index, depth, 0, kmin[0], kmax[0]);
    const KeySpan sy = leaf_span(index, depth, 1, kmin[1], kmax[1]);
    const KeySpan sz = leaf_span(index, depth, 2, kmin[2], kmax[2]);
    if (sx.empty() || sy.empty() || sz.empty()) continue;
    int c0, c1, r0, r1;
    cell_range(low(sx.lo), low(sx.hi) + res, query.min_xy.x(), answer.cols, c0, c1);
    cell_range(low(sy.lo), low(sy.hi) + res, query.min_xy.y(), answer.rows, r0, r1);
    if (c0 > c1 || r0 > r1) continue;
    if (!tree.isNodeOccupied(*it)) {
      for (int r = r0; r <= r1; ++r)
        for (int c = c0; c <= c1; ++c) {
          ElevationCell& cell = answer.cells[static_cast<size_t>(r) * answer.cols + c];
          if (cell.state == Occupancy::kUnknown) cell.state = Occupancy::kFree;
        }
      continue;
    }
    per_col.assign(static_cast<size_t>(c1 - c0 + 1), 0);
    per_row.assign(static_cast<size_t>(r1 - r0 + 1), 0);
    columns_per_cell(sx, query.min_xy.x(), answer.cols, c0, per_col);
    columns_per_cell(sy, query.min_xy.y(), answer.rows, r0, per_row);
    const auto top_layer = static_cast<octomap::key_type>(sz.hi);
    const float top = static_cast<float>(low(sz.hi) + res);
    const float bottom = static_cast<float>(low(sz.lo));
    for (int r = r0; r <= r1; ++r) {
      for (int c = c0; c <= c1; ++c) {
        const uint64_t columns =
            uint64_t{per_col[static_cast<size_t>(c - c0)]} * per_row[static_cast<size_t>(r - r0)];
        if (columns == 0) continue;
        const size_t i = static_cast<size_t>(r) * answer.cols + c;
        ElevationCell& cell = answer.cells[i];
        if (cell.state != Occupancy::kOccupied) {
          cell = ElevationCell{};
          cell.state = Occupancy::kOccupied;
          cell.top_z = top;
          cell.bottom_z = bottom;
          top_key[i] = top_layer;
        } else if (top_layer > top_key[i]) {
          // A higher layer: what supported the old top lies below it now.
          cell.top_z = top;
          cell.top_support = 0;
          top_key[i] = top_layer;
        }
        if (bottom < cell.bottom_z) cell.bottom_z = bottom;
        cell.occupied_voxels = add_saturated(cell.occupied_voxels, columns * sz.count());
        // Its top layer is one voxel per column.
        if (top_layer == top_key[i]) cell.top_support = add_saturated(cell.top_support, columns);
      }
    }
  }
  return answer;
}

}  // namespace

Result<ElevationAnswer> elevation_grid(const octomap::OcTree& tree, const MapConfig::Limits& limits,
                                       const ElevationQuery& query) {
  return column_grid(tree, limits, query, "elevation query");
}

Result<StepHeightAnswer> step_height(const octomap::OcTree& tree, const MapConfig::Limits& limits,
                                     const StepHeightQuery& query) {
  auto grid = column_grid(tree, limits, query, "step-height query");
  if (!grid) return Result<StepHeightAnswer>::failure(grid.error());
  StepHeightAnswer answer;
  const auto top = [&](int col, int row) -> const ElevationCell* {
    if (col >= grid->cols || row >= grid->rows) return nullptr;
    const ElevationCell& c = grid->at(col, row);
    return c.state == Occupancy::kOccupied ? &c : nullptr;
  };
  const auto point = [&](int col, int row, float z) {
    const Eigen::Vector2d centre = grid->origin_xy + grid->cell_size_m * Eigen::Vector2d(col, row);
    return Eigen::Vector3d(centre.x(), centre.y(), z);
  };
  for (int row = 0; row < grid->rows; ++row) {
    for (int col = 0; col < grid->cols; ++col) {
      const ElevationCell* here = top(col, row);
      if (!here) continue;
      for (const auto& [ncol, nrow] : {std::pair{col + 1, row}, std::pair{col, row + 1}}) {
        const ElevationCell* next = top(ncol, nrow);
        if (!next) continue;
        ++answer.pairs_compared;
        // In double: the difference of two floats is exact there.
        const double step = std::abs(double{next->top_z} - double{here->top_z});
        if (answer.found && !(step > answer.step_m)) continue;
        answer.found = true;
        answer.step_m = step;
        const bool here_lower = here->top_z <= next->top_z;
        answer.low = here_lower ? point(col, row, here->top_z) : point(ncol, nrow, next->top_z);
        answer.high = here_lower ? point(ncol, nrow, next->top_z) : point(col, row, here->top_z);
      }
    }
  }
  return answer;
}

Result<std::string> serialize_tree(const octomap::OcTree& tree, MapFormat format) {
  std::ostringstream out(std::ios::out | std::ios::binary);
  const bool ok = format == MapFormat::kBinary ? tree.writeBinaryConst(out) : tree.write(out);
  if (!ok || !out) return Result<std::string>::failure("cannot serialize the octree");
  return out.str();
}

}  // namespace rgbd::map::detail
