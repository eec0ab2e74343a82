#include "map_server/core/map_files.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <type_traits>

#include <octomap/AbstractOcTree.h>

#include "common/checksum.hpp"

namespace rgbd::map::detail {

namespace {

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::string errno_text() {
  return std::strerror(errno);
}

}  // namespace

Result<MapFormat> format_of_path(const std::string& path) {
  if (ends_with(path, ".bt")) return MapFormat::kBinary;
  if (ends_with(path, ".ot")) return MapFormat::kFull;
  return Result<MapFormat>::failure("'" + path + "': the map file must end in .bt or .ot");
}

void configure_tree(octomap::OcTree& tree, const MapConfig& config) {
  const MapConfig::SensorModel& m = config.sensor_model;
  tree.setProbHit(m.prob_hit);
  tree.setProbMiss(m.prob_miss);
  tree.setClampingThresMin(m.clamping_min);
  tree.setClampingThresMax(m.clamping_max);
  tree.setOccupancyThres(m.occupancy_threshold);
}

std::unique_ptr<octomap::OcTree> make_tree(const MapConfig& config) {
  auto tree = std::make_unique<octomap::OcTree>(config.tree.resolution_m);
  configure_tree(*tree, config);
  return tree;
}

namespace {

// OctoMap's readers trust their input: on a short or corrupt file they use
// bytes they never read and recurse without a depth limit (a stack overflow
// under ASan). The structure is checked here first, on the file's bytes,
// with bounds and the tree's depth limit.
constexpr unsigned kMaxDepth = 16;

struct Header {
  std::string id;
  size_t size = 0;
  double res = 0.0;
  size_t data = 0;  // offset of the first data byte
};

Result<Header> parse_header(const std::string& bytes, const std::string& first_line) {
  using R = Result<Header>;
  std::istringstream in(bytes);
  std::string line;
  if (!std::getline(in, line) || line.rfind(first_line, 0) != 0)
    return R::failure("does not start with '" + first_line + "'");
  Header h;
  bool have_size = false, have_res = false;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::string key;
    fields >> key;
    if (key == "data") {
      if (h.id.empty() || !have_size || !have_res) return R::failure("incomplete header");
      // A "data" line without a newline ends the stream: tellg() is then -1.
      const std::streamoff at = in.tellg();
      if (at < 0 || static_cast<size_t>(at) > bytes.size())
        return R::failure("nothing after the 'data' line");
      h.data = static_cast<size_t>(at);
      return h;
    }
    if (key == "id") fields >> h.id;
    if (key == "size") have_size = static_cast<bool>(fields >> h.size);
    if (key == "res") have_res = static_cast<bool>(fields >> h.res);
  }
  return R::failure("no data section");
}

// .ot node: float log-odds, a byte of child flags, then the children.
bool check_full_node(const std::string& b, size_t& at, unsigned depth, size_t& nodes) {
  if (at > b.size() || b.size() - at < sizeof(float) + 1) return false;
  float value;
  std::memcpy(&value, b.data() + at, sizeof(float));
  const auto children = static_cast<unsigned char>(b[at + sizeof(float)]);
  at += sizeof(float) + 1;
  ++nodes;
  if (!std::isfinite(value) || (depth == kMaxDepth && children != 0)) return false;
  for (unsigned i = 0; i < 8; ++i)
    if ((children >> i) & 1U)
      if (!check_full_node(b, at, depth + 1, nodes)) return false;
  return true;
}

// .bt inner node: two bytes of 2-bit child codes (00 unknown, 01 occupied,
// 10 free, 11 inner), then the inner children.
bool check_binary_node(const std::string& b, size_t& at, unsigned depth, size_t& nodes) {
  if (depth >= kMaxDepth || at > b.size() || b.size() - at < 2) return false;
  const unsigned codes = static_cast<unsigned char>(b[at]) |
                         static_cast<unsigned>(static_cast<unsigned char>(b[at + 1])) << 8;
  at += 2;
  for (unsigned i = 0; i < 8; ++i) {
    const unsigned code = (codes >> (2 * i)) & 3U;
    if (code != 0) ++nodes;
    if (code == 3 && !check_binary_node(b, at, depth + 1, nodes)) return false;
  }
  return true;
}

Status check_tree_bytes(const std::string& bytes, MapFormat format) {
  const bool binary = format == MapFormat::kBinary;
  auto header =
      parse_header(bytes, binary ? "# Octomap OcTree binary file" : "# Octomap OcTree file");
  if (!header) return Status::failure(header.error());
  if (header->id != "OcTree") return Status::failure("holds a " + header->id + ", not an OcTree");
  if (header->size == 0) return Status::success();
  size_t at = header->data, nodes = 0;
  const bool ok = binary ? (++nodes, check_binary_node(bytes, at, 0, nodes))
                         : check_full_node(bytes, at, 0, nodes);
  if (!ok) return Status::failure("truncated or corrupt tree data");
  if (nodes != header->size)
    return Status::failure("holds " + std::to_string(nodes) + " nodes, the header says " +
                           std::to_string(header->size));
  return Status::success();
}

Result<std::string> read_whole_file(const std::string& path) {
  std::ifstream file(path, std::ios::in | std::ios::binary);
  if (!file) return Result<std::string>::failure("cannot open '" + path + "': " + errno_text());
  std::ostringstream content;
  content << file.rdbuf();
  return content.str();
}

// `what` names the bytes in messages ("'map.ot'", "the state's tree").
Result<std::unique_ptr<octomap::OcTree>> parse_tree_bytes(const std::string& bytes,
                                                          MapFormat format, const MapConfig& config,
                                                          const std::string& what) {
  using R = Result<std::unique_ptr<octomap::OcTree>>;
  const char* kind = format == MapFormat::kBinary ? ".bt" : ".ot";
  if (Status valid = check_tree_bytes(bytes, format); !valid)
    return R::failure(what + " is not a readable OctoMap " + kind + " file: " + valid.error());

  std::istringstream in(bytes);
  std::unique_ptr<octomap::OcTree> tree;
  if (format == MapFormat::kBinary) {
    // readBinary gives occupied voxels the clamping maximum and free ones the
    // minimum of the tree it reads into: configure first.
    tree = make_tree(config);
    if (!tree->readBinary(in))
      return R::failure(what + " is not a readable OctoMap binary (.bt) file");
  } else {
    std::unique_ptr<octomap::AbstractOcTree> any(octomap::AbstractOcTree::read(in));
    auto* octree = dynamic_cast<octomap::OcTree*>(any.get());
    if (!octree) return R::failure(what + " is not a readable OctoMap (.ot) file");
    any.release();
    tree.reset(octree);
    configure_tree(*tree, config);
  }
  if (std::abs(tree->getResolution() - config.tree.resolution_m) > 1e-9) {
    std::ostringstream reason;
    reason << what << " has resolution " << tree->getResolution()
           << " m, the map is configured for " << config.tree.resolution_m << " m";
    return R::failure(reason.str());
  }
  return R(std::move(tree));
}

// --- the resume state: little-endian fields ---
constexpr char kStateMagic[8] = {'R', 'G', 'B', 'D', 'M', 'A', 'P', 'S'};
constexpr uint32_t kStateFormat = 1;
// Far more keyframes than any session makes; bounds what a corrupt count
// can make the reader reserve.
constexpr uint64_t kMaxStateKeyframes = uint64_t{1} << 24;

template <typename T>
void put(std::string& out, T v) {
  static_assert(std::is_trivially_copyable_v<T>);
  char raw[sizeof(T)];
  std::memcpy(raw, &v, sizeof(T));
  out.append(raw, sizeof(T));
}

class StateReader {
 public:
  explicit StateReader(const std::string& bytes) : bytes_(bytes) {}
  template <typename T>
  bool get(T& v) {
    if (bytes_.size() - at_ < sizeof(T)) return false;
    std::memcpy(&v, bytes_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return true;
  }
  bool get_bytes(uint64_t n, std::string& out) {
    if (bytes_.size() - at_ < n) return false;
    out.assign(bytes_, at_, n);
    at_ += n;
    return true;
  }
  void skip(size_t n) { at_ += std::min(n, remaining()); }
  size_t remaining() const { return bytes_.size() - at_; }

 private:
  const std::string& bytes_;
  size_t at_ = 0;
};

bool is_rigid(const Pose& T) {
  if (!T.matrix().allFinite()) return false;
  const Eigen::Matrix3d R = T.linear();
  return (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-6 && R.determinant() > 0.0;
}

}  // namespace

Result<std::unique_ptr<octomap::OcTree>> read_tree_file(const std::string& path,
                                                        const MapConfig& config) {
  using R = Result<std::unique_ptr<octomap::OcTree>>;
  auto format = format_of_path(path);
  if (!format) return R::failure(format.error());
  auto bytes = read_whole_file(path);
  if (!bytes) return R::failure(bytes.error());
  return parse_tree_bytes(*bytes, *format, config, "'" + path + "'");
}

std::string resume_state_path(const std::string& autosave_path) {
  return autosave_path + ".state";
}

std::string serialize_resume_state(const std::string& tree_ot, const std::string* base_ot,
                                   const std::vector<std::pair<int64_t, Pose>>& keyframes,
                                   uint64_t map_version, uint64_t graph_version) {
  std::string out(kStateMagic, sizeof(kStateMagic));
  put(out, kStateFormat);
  put(out, map_version);
  put(out, graph_version);
  put(out, static_cast<uint64_t>(keyframes.size()));
  for (const auto& [id, pose] : keyframes) {
    put(out, id);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) put(out, pose.matrix()(r, c));
  }
  put(out, static_cast<uint64_t>(tree_ot.size()));
  out += tree_ot;
  put(out, static_cast<uint64_t>(base_ot ? base_ot->size() : 0));
  if (base_ot) out += *base_ot;
  put(out, crc32(out.data(), out.size()));
  return out;
}

Result<ResumeState> parse_resume_state(const std::string& bytes, const MapConfig& config) {
  using R = Result<ResumeState>;
  if (bytes.size() < sizeof(kStateMagic) + sizeof(uint32_t) ||
      bytes.compare(0, sizeof(kStateMagic), kStateMagic, sizeof(kStateMagic)) != 0)
    return R::failure("not a map state file (bad magic)");
  uint32_t stored_crc = 0;
  std::memcpy(&stored_crc, bytes.data() + bytes.size() - sizeof(uint32_t), sizeof(uint32_t));
  if (crc32(bytes.data(), bytes.size() - sizeof(uint32_t)) != stored_crc)
    return R::failure("checksum mismatch (truncated or corrupt)");
  const std::string body = bytes.substr(0, bytes.size() - sizeof(uint32_t));
  StateReader in(body);
  in.skip(sizeof(kStateMagic));
  uint32_t format = 0;
  ResumeState state;
  uint64_t count = 0;
  if (!in.get(format) || format != kStateFormat)
    return R::failure("unsupported map state format " + std::to_string(format));
  if (!in.get(state.map_version) || !in.get(state.graph_version) || !in.get(count))
    return R::failure("truncated header");
  if (count > kMaxStateKeyframes ||
      count * (sizeof(int64_t) + 12 * sizeof(double)) > in.remaining())
    return R::failure("keyframe count " + std::to_string(count) + " does not fit the file");
  state.keyframes.reserve(count);
  int64_t previous = 0;
  for (uint64_t k = 0; k < count; ++k) {
    int64_t id = 0;
    Pose pose = Pose::Identity();
    in.get(id);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) in.get(pose.matrix()(r, c));
    if (k > 0 && id <= previous) return R::failure("keyframe ids are not increasing");
    if (!is_rigid(pose))
      return R::failure("keyframe " + std::to_string(id) + ": pose is not a rigid transform");
    previous = id;
    state.keyframes.emplace_back(id, pose);
  }
  for (auto* target : {&state.tree, &state.base}) {
    uint64_t size = 0;
    std::string tree;
    if (!in.get(size) || !in.get_bytes(size, tree)) return R::failure("truncated tree");
    if (size == 0 && target == &state.base) continue;
    auto parsed = parse_tree_bytes(tree, MapFormat::kFull, config,
                                   target == &state.tree ? "the state's tree" : "the state's base");
    if (!parsed) return R::failure(parsed.error());
    *target = std::move(*parsed);
  }
  if (in.remaining() != 0) return R::failure("unexpected bytes after the trees");
  return R(std::move(state));
}

Result<ResumeState> read_resume_state(const std::string& path, const MapConfig& config) {
  auto bytes = read_whole_file(path);
  if (!bytes) return Result<ResumeState>::failure(bytes.error());
  auto state = parse_resume_state(*bytes, config);
  if (!state) return Result<ResumeState>::failure("'" + path + "': " + state.error());
  return state;
}

}  // namespace rgbd::map::detail
