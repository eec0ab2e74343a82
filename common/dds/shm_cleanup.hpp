#pragma once

#include <cstddef>
#include <string>

namespace rgbd::dds {

struct ShmCleanup {
  size_t ports_removed = 0;
  size_t segments_removed = 0;
  size_t in_use = 0;  // ports and segments a live process holds
};

// Removes the shared-memory files that Fast DDS processes killed without a
// shutdown (kill -9, power loss) left behind in `dir`: a port or segment
// whose lock file ("_el" / "_sl") no live process holds locked. A live
// owner keeps its lock file flock()ed for as long as it uses the file, so
// such files are never touched. The protocol is the one `fastdds shm clean`
// follows. Any thread; cheap when nothing is left over.
ShmCleanup clean_zombie_shm(const std::string& dir = "/dev/shm");

// clean_zombie_shm() once per process, before its first participant, with a
// log line when it removed anything. Participant::create calls it.
void clean_zombie_shm_once();

}  // namespace rgbd::dds
