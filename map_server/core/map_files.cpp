#include "map_server/core/map_files.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include <octomap/AbstractOcTree.h>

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

Status write_file_atomically(const std::string& path, const std::string& bytes) {
  static std::atomic<unsigned> counter{0};
  const std::string tmp =
      path + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter.fetch_add(1));
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return Status::failure("cannot create '" + tmp + "': " + errno_text());
  size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const std::string reason = errno_text();
      ::close(fd);
      std::remove(tmp.c_str());
      return Status::failure("cannot write '" + tmp + "': " + reason);
    }
    written += static_cast<size_t>(n);
  }
  // Without the sync a crash after the rename could leave an empty file
  // under the final name.
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const std::string reason = errno_text();
    std::remove(tmp.c_str());
    return Status::failure("cannot flush '" + tmp + "': " + reason);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string reason = errno_text();
    std::remove(tmp.c_str());
    return Status::failure("cannot rename '" + tmp + "' to '" + path + "': " + reason);
  }
  return Status::success();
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
      h.data = static_cast<size_t>(in.tellg());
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
  if (at + sizeof(float) + 1 > b.size()) return false;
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
  if (depth >= kMaxDepth || at + 2 > b.size()) return false;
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

}  // namespace

Result<std::unique_ptr<octomap::OcTree>> read_tree_file(const std::string& path,
                                                        const MapConfig& config) {
  using R = Result<std::unique_ptr<octomap::OcTree>>;
  auto format = format_of_path(path);
  if (!format) return R::failure(format.error());
  std::string bytes;
  {
    std::ifstream file(path, std::ios::in | std::ios::binary);
    if (!file) return R::failure("cannot open '" + path + "': " + errno_text());
    std::ostringstream content;
    content << file.rdbuf();
    bytes = content.str();
  }
  if (Status valid = check_tree_bytes(bytes, *format); !valid)
    return R::failure("'" + path + "' is not a readable OctoMap " +
                      (*format == MapFormat::kBinary ? ".bt" : ".ot") + " file: " + valid.error());

  std::istringstream in(bytes);
  std::unique_ptr<octomap::OcTree> tree;
  if (*format == MapFormat::kBinary) {
    // readBinary gives occupied voxels the clamping maximum and free ones the
    // minimum of the tree it reads into: configure first.
    tree = make_tree(config);
    if (!tree->readBinary(in))
      return R::failure("'" + path + "' is not a readable OctoMap binary (.bt) file");
  } else {
    std::unique_ptr<octomap::AbstractOcTree> any(octomap::AbstractOcTree::read(in));
    auto* octree = dynamic_cast<octomap::OcTree*>(any.get());
    if (!octree) return R::failure("'" + path + "' is not a readable OctoMap (.ot) file");
    any.release();
    tree.reset(octree);
    configure_tree(*tree, config);
  }
  if (std::abs(tree->getResolution() - config.tree.resolution_m) > 1e-9) {
    std::ostringstream reason;
    reason << "'" << path << "' has resolution " << tree->getResolution()
           << " m, the map is configured for " << config.tree.resolution_m << " m";
    return R::failure(reason.str());
  }
  return R(std::move(tree));
}

}  // namespace rgbd::map::detail
