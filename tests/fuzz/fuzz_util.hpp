#pragma once

// Helpers shared by the libFuzzer targets of tests/fuzz/: an in-memory file
// for readers that take a path, the checksums some formats carry (so that a
// fuzzer can get past them and reach the parser behind), and a check that
// aborts with a message (a finding) when a property fails.

#include <sys/mman.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "common/checksum.hpp"

namespace rgbd::fuzz {

// A property of the code under test does not hold: print and abort, which
// libFuzzer records as a crash with this input.
[[noreturn]] inline void fail(const char* what, const std::string& detail = "") {
  std::fprintf(stderr, "FUZZ PROPERTY VIOLATED: %s %s\n", what, detail.c_str());
  std::abort();
}

#define RGBD_FUZZ_CHECK(cond, detail)               \
  do {                                              \
    if (!(cond)) ::rgbd::fuzz::fail(#cond, detail); \
  } while (0)

// A file in memory (memfd) with a path the code under test can open, for
// readers that only take a path. Rewritten for every input; no disk I/O.
class MemFile {
 public:
  explicit MemFile(const char* name) {
    fd_ = ::memfd_create(name, MFD_CLOEXEC);
    if (fd_ < 0) {
      std::perror("memfd_create");
      std::abort();
    }
    path_ = "/proc/self/fd/" + std::to_string(fd_);
  }
  ~MemFile() { ::close(fd_); }
  MemFile(const MemFile&) = delete;
  MemFile& operator=(const MemFile&) = delete;

  // Replaces the content with bytes; returns the path.
  const std::string& write(const uint8_t* data, size_t size) {
    if (::ftruncate(fd_, 0) != 0) std::abort();
    size_t done = 0;
    while (done < size) {
      const ssize_t n = ::pwrite(fd_, data + done, size - done, static_cast<off_t>(done));
      if (n <= 0) std::abort();
      done += static_cast<size_t>(n);
    }
    return path_;
  }
  const std::string& path() const { return path_; }

 private:
  int fd_ = -1;
  std::string path_;
};

// CRC-32 (IEEE 802.3, zlib's crc32): PNG chunks, recording records, map
// resume states.
inline uint32_t crc32(const uint8_t* data, size_t size) {
  return ::rgbd::crc32(data, size);
}

// Adler-32 (RFC 1950): the RVL stream's checksum.
inline uint32_t adler32(const uint8_t* data, size_t size) {
  uint32_t a = 1;
  uint32_t b = 0;
  for (size_t i = 0; i < size; ++i) {
    a = (a + data[i]) % 65521u;
    b = (b + a) % 65521u;
  }
  return (b << 16) | a;
}

inline uint32_t get_u32_le(const uint8_t* p) {
  return uint32_t{p[0]} | uint32_t{p[1]} << 8 | uint32_t{p[2]} << 16 | uint32_t{p[3]} << 24;
}
inline void put_u32_le(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
}
inline uint32_t get_u32_be(const uint8_t* p) {
  return uint32_t{p[0]} << 24 | uint32_t{p[1]} << 16 | uint32_t{p[2]} << 8 | uint32_t{p[3]};
}
inline void put_u32_be(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<uint8_t>(v >> (24 - 8 * i));
}

}  // namespace rgbd::fuzz
