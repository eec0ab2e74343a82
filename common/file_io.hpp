#pragma once

#include <string>

#include "common/result.hpp"

namespace rgbd {

// Writes bytes to a temporary file beside path (path + ".tmp.<pid>.<n>"),
// syncs it and renames it over path, so that readers, a kill at any moment
// and a power cut see the old file or the new one, never a part. Concurrent
// writers to one path do not collide. Temporary files beside path whose
// writer process is gone (killed mid-write) are removed first, so crashes do
// not pile them up.
Status write_file_atomically(const std::string& path, const std::string& bytes);

}  // namespace rgbd
