#include "common/dds/shm_cleanup.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cctype>
#include <filesystem>
#include <mutex>
#include <system_error>
#include <vector>

#include "common/logging.hpp"

namespace rgbd::dds {

namespace {

namespace fs = std::filesystem;

bool ends_with(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

// "fastrtps_port<digits>" (a port) or "fastrtps_<16 hex or lower-case>"
// (a segment), the name of the file a lock file guards.
enum class ShmKind { kNone, kPort, kSegment };
ShmKind kind_of(const std::string& guarded) {
  const std::string prefix = "fastrtps_";
  if (guarded.rfind(prefix, 0) != 0) return ShmKind::kNone;
  const std::string rest = guarded.substr(prefix.size());
  if (rest.rfind("port", 0) == 0) {
    const std::string digits = rest.substr(4);
    if (digits.empty() || digits.size() > 5) return ShmKind::kNone;
    for (char c : digits)
      if (!std::isdigit(static_cast<unsigned char>(c))) return ShmKind::kNone;
    return ShmKind::kPort;
  }
  if (rest.size() != 16) return ShmKind::kNone;
  for (char c : rest)
    if (!std::isdigit(static_cast<unsigned char>(c)) && !(c >= 'a' && c <= 'z'))
      return ShmKind::kNone;
  return ShmKind::kSegment;
}

// True when nobody holds the lock file; the caller then owns the lock until
// `fd` is closed.
bool lock_is_free(const fs::path& lock_file, int* fd) {
  *fd = ::open(lock_file.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC);
  if (*fd < 0) return false;
  if (::flock(*fd, LOCK_EX | LOCK_NB) == 0) return true;
  ::close(*fd);
  *fd = -1;
  return false;
}

}  // namespace

ShmCleanup clean_zombie_shm(const std::string& dir) {
  ShmCleanup result;
  std::error_code ec;
  std::vector<fs::path> locks;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (ends_with(name, "_el") || ends_with(name, "_sl")) locks.push_back(entry.path());
  }
  for (const fs::path& lock : locks) {
    const std::string name = lock.filename().string();
    const std::string guarded = name.substr(0, name.size() - 3);
    const ShmKind kind = kind_of(guarded);
    if (kind == ShmKind::kNone) continue;
    int fd = -1;
    if (!lock_is_free(lock, &fd)) {
      ++result.in_use;
      continue;
    }
    fs::remove(fs::path(dir) / guarded, ec);
    if (kind == ShmKind::kPort) {
      fs::remove(fs::path(dir) / ("sem." + guarded + "_mutex"), ec);
      ++result.ports_removed;
    } else {
      ++result.segments_removed;
    }
    fs::remove(lock, ec);
    ::close(fd);
  }
  return result;
}

void clean_zombie_shm_once() {
  static std::once_flag once;
  std::call_once(once, [] {
    const ShmCleanup c = clean_zombie_shm();
    if (c.ports_removed + c.segments_removed > 0)
      get_logger("dds")->info(
          "removed {} shared-memory port(s) and {} segment(s) left by processes that died",
          c.ports_removed, c.segments_removed);
  });
}

}  // namespace rgbd::dds
