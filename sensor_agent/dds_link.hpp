#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "common/result.hpp"
#include "sensor_agent/frame_link.hpp"

namespace rgbd::agent {

struct DdsLinkOptions {
  std::string xml;      // Fast DDS XML profile file
  std::string profile;  // participant profile in it
  uint32_t domain = 0;
  bool replay = true;  // rgbd/frames reliable KEEP_ALL (else best-effort keep-last)
  bool acks = false;   // subscribe to rgbd/frame_ack (pacing, unacknowledged count)
  // Samples a replay writer keeps for a slow reader. Twice the server's
  // reader history (16): with equal depths Fast DDS 2.9 stalled a write for
  // the whole max_blocking (10 s) in about half of the fast-consumer runs of
  // pose_latency_benchmark; with a deeper writer never (0 of 34).
  int32_t replay_depth = 32;
  int32_t live_depth = 2;
  // Tests only: lossy UDP instead of the profile's transports
  // (dds::ParticipantOptions::test_loss_percent).
  std::optional<double> test_loss_percent;
};

// The agent's DDS topics behind FrameLink: rgbd/frames, rgbd/end_of_stream
// (reliable, transient local, so a late reader still learns the count),
// agent/status, and (options.acks) a reader of rgbd/frame_ack. Fast DDS
// stays out of this header. Fails with the reason when the profile file,
// the profile or an endpoint cannot be created.
Result<std::unique_ptr<FrameLink>> create_dds_link(const DdsLinkOptions& options);

}  // namespace rgbd::agent
