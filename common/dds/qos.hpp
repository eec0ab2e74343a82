#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

namespace rgbd::dds {

// The few QoS combinations this system uses (DESIGN.md, "Topics"). Chosen
// per topic in code, so every process agrees without sharing XML QoS.
enum class QosKind {
  // Best-effort, volatile, keep-last `depth`: live frames and poses, where a
  // late sample is worth less than the next one.
  kLive,
  // Reliable, volatile, KEEP_ALL with `depth` as the resource limit: replay
  // that must not lose a frame. The writer blocks (up to `max_blocking`) when
  // the reader's history is full. RELIABLE + KEEP_LAST lost samples in the
  // STACK.md measurements, hence KEEP_ALL.
  kReplay,
  // Reliable, transient-local, keep-last `depth`: keyframes and the graph; a
  // late joiner gets the last `depth` samples.
  kLatched,
  // Reliable, transient-local, keep-last 1: the newest status counters.
  kStatus,
  // Reliable, volatile, keep-last `depth`: request/reply. A writer never
  // blocks (a planner client has at most its max_in_flight requests, 32 by
  // default, awaiting replies, so `depth` is never reached);
  // KEEP_ALL here timed out ~2 % of map requests at 120 requests/s with the
  // reader far from full (map_query_benchmark), a Fast DDS 2.9 quirk.
  kService,
};

struct TopicQos {
  QosKind kind = QosKind::kLive;
  // History depth (kLive, kLatched) or max samples in each history (kReplay).
  int32_t depth = 2;
  // How long a reliable write may block on a full history before failing.
  std::chrono::milliseconds max_blocking{5000};
  // > 0: automatic liveliness with this lease on writer and reader, so the
  // reader learns within the lease that a writer's process died (kill -9,
  // power loss) instead of after the participant lease (20 s). Both sides
  // of a topic must use it (a reader asking for it does not match a writer
  // without it).
  std::chrono::milliseconds liveliness{0};

  TopicQos with_liveliness(std::chrono::milliseconds lease) const {
    TopicQos q = *this;
    q.liveliness = lease;
    return q;
  }

  static TopicQos live(int32_t depth = 2) { return {QosKind::kLive, depth, {}, {}}; }
  static TopicQos replay(int32_t max_samples = 16,
                         std::chrono::milliseconds max_blocking = std::chrono::seconds(10)) {
    return {QosKind::kReplay, max_samples, max_blocking, {}};
  }
  static TopicQos latched(int32_t depth) {
    return {QosKind::kLatched, depth, std::chrono::milliseconds(5000), {}};
  }
  static TopicQos status() { return {QosKind::kStatus, 1, std::chrono::milliseconds(1000), {}}; }
  // The depth must exceed the replies written between two heartbeats (100 ms):
  // 8 clients at ~6000 replies/s lost 1 of 16 000 with 256 when each read
  // all replies (before the reply filter).
  static TopicQos service(int32_t depth = 1024) {
    return {QosKind::kService, depth, std::chrono::milliseconds(1000), {}};
  }
};

// A reader's content filter: "<field> = %0", <field> the sample type's
// first member, a string, and the parameter its value as a string literal
// ("'planner-3'"). rgbd's own filter class compares that string as it lies
// in the serialized sample; every rgbd participant registers it, so a
// writer in another process (no data sharing, no multicast reader: Fast
// DDS 2.9's conditions) evaluates it once per sample and sends the reader
// only what passes; in one process the reader evaluates it. Either way the
// reader never takes what fails it. Fast DDS's SQL filter is not used: it
// needs the types' TypeObjects (fastddsgen -typeobject) and built a dynamic
// copy of the whole sample per reader, ~300 us per map reply on the map
// server's request thread (map_query_benchmark).
struct ContentFilter {
  std::string expression;
  std::vector<std::string> parameters;
};

// History a map/updates reader (viewer, planner mirror) asks for: at least
// the map server's writer history (2 * snapshot_every, 32 by default), so a
// late reader is handed a snapshot and every delta after it; deeper costs
// nothing while the reader keeps up.
inline constexpr int32_t kMapUpdatesReaderHistory = 64;

// rgbd/frames: the agent's writer and the SLAM server's reader share this
// liveliness lease, so a dead agent is noticed within a second.
inline constexpr std::chrono::milliseconds kFramesLiveliness{1000};

}  // namespace rgbd::dds
