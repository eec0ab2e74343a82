#pragma once

#include <cstddef>
#include <cstdint>

namespace rgbd {

// CRC-32 as zlib and PNG compute it, so that files written with it can be
// checked with any standard tool (e.g. Python's zlib.crc32).
uint32_t crc32(const void* data, size_t size);

}  // namespace rgbd
