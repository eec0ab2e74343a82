#include "common/allocator_tuning.hpp"

#include <malloc.h>

namespace rgbd {

void keep_frame_buffers_in_heap() {
  // 32 MiB is glibc's upper limit for the mmap threshold on 64-bit.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
}

}  // namespace rgbd
