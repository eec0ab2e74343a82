#pragma once

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>

#include "common/codecs/encoded_frame.hpp"
#include "common/process_status.hpp"
#include "common/result.hpp"

namespace rgbd::agent {

// The consumer's word that it has finished with a frame (rgbd/frame_ack).
struct FrameAckInfo {
  uint64_t seq = 0;
  uint64_t frames_consumed = 0;
  bool accepted = true;
};

// Where the agent's frames go: the DDS topics in the process
// (sensor_agent/dds_link.hpp), an in-memory fake in the tests. The agent
// logic sees only this, so it carries no DDS header. Called from the agent's
// one thread.
class FrameLink {
 public:
  virtual ~FrameLink() = default;

  // Blocks until at least one frame subscriber matched; false on timeout.
  virtual bool wait_for_subscriber(std::chrono::milliseconds timeout) = 0;
  // Frame subscribers matched now.
  virtual size_t subscribers() const = 0;
  // Sends one frame; a reliable link may block while the readers are full and
  // fails when that lasts too long.
  virtual Status send(const codec::EncodedFrame& frame) = 0;
  // The next acknowledgement from the consumer, waiting up to `timeout`;
  // nullopt on timeout. Only links made for reliable pacing deliver any.
  virtual std::optional<FrameAckInfo> next_ack(std::chrono::milliseconds timeout) = 0;
  virtual Status send_status(const ProcessStatusRecord& status) = 0;
  // The end of the stream: how many frames were sent and the last sequence.
  virtual Status send_end_of_stream(uint64_t frame_count, uint64_t last_seq) = 0;
  // Blocks until every matched reliable reader acknowledged everything sent.
  virtual Status flush(std::chrono::milliseconds timeout) = 0;
  virtual std::string describe() const = 0;
};

}  // namespace rgbd::agent
