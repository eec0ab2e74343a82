#pragma once

namespace rgbd {

// Every frame allocates and frees a few buffers of 0.3-1 MB (decoded images,
// encoded bytes, DDS samples). glibc serves those with mmap and returns them
// with munmap, so each frame pays fresh page faults on touching them: a
// quarter of the agent's CPU in perf. Raising the mmap and trim thresholds
// keeps such buffers in the heap for reuse. Call once at the start of main.
void keep_frame_buffers_in_heap();

}  // namespace rgbd
