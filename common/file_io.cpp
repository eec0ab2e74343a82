#include "common/file_io.hpp"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <system_error>

namespace rgbd {

namespace {

std::string errno_text() {
  return std::strerror(errno);
}

// Removes "<name>.tmp.<pid>.<n>" beside path for every pid that no longer runs.
void remove_orphaned_temporaries(const std::string& path) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  const std::string prefix = target.filename().string() + ".tmp.";
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.compare(0, prefix.size(), prefix) != 0) continue;
    char* rest = nullptr;
    const long pid = std::strtol(name.c_str() + prefix.size(), &rest, 10);
    if (pid <= 0 || rest == nullptr || *rest != '.') continue;
    if (::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH) {
      std::error_code ignored;
      fs::remove(it->path(), ignored);
    }
  }
}

}  // namespace

Status write_file_atomically(const std::string& path, const std::string& bytes) {
  static std::atomic<unsigned> counter{0};
  remove_orphaned_temporaries(path);
  const std::string tmp =
      path + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter.fetch_add(1));
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return Status::failure("cannot create '" + tmp + "': " + errno_text());
  const auto fail = [&](const std::string& what) {
    const std::string reason = errno_text();
    std::remove(tmp.c_str());
    return Status::failure(what + " '" + tmp + "': " + reason);
  };
  size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const Status failed = fail("cannot write");
      ::close(fd);
      return failed;
    }
    written += static_cast<size_t>(n);
  }
  // Without the sync a power cut after the rename could leave an empty or
  // short file under the final name (the rename reaching the disk first).
  if (::fsync(fd) != 0) {
    const Status failed = fail("cannot sync");
    ::close(fd);
    return failed;
  }
  if (::close(fd) != 0) return fail("cannot close");
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string reason = errno_text();
    std::remove(tmp.c_str());
    return Status::failure("cannot rename '" + tmp + "' to '" + path + "': " + reason);
  }
  return Status::success();
}

}  // namespace rgbd
