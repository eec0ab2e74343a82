#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "common/codecs/encoded_frame.hpp"
#include "common/result.hpp"
#include "common/sources/frame_source.hpp"
#include "common/timing.hpp"
#include "sensor_agent/agent_config.hpp"

namespace rgbd::agent {

// One item of the agent's frame stream: an encoded frame ready to send, the
// end, or a source frame that was skipped (reason given).
struct ProducedItem {
  enum class Kind { kFrame, kEnd, kBad };
  Kind kind = Kind::kEnd;
  codec::EncodedFrame frame;
  std::string error;
};

// Encoded frames from a source, numbered 0, 1, 2... with no gap (bad source
// frames do not take a number). With `loop` the source starts again at its
// end and the stamps continue from where the last pass stopped, so they keep
// rising. Stage wall times go to the StageTimings given to next(). One thread.
class FrameProducer {
 public:
  virtual ~FrameProducer() = default;
  ProducedItem next(StageTimings& timings);
  virtual std::string describe() const = 0;
  // Frames per pass when known (for progress display).
  virtual std::optional<size_t> size_hint() const = 0;
  // The camera id the frames carry.
  virtual const std::string& camera_id() const = 0;
  // The robot's mounting every frame carries from now on (nothing: none).
  void set_mounting(std::optional<codec::EncodedFrame::Mounting> mounting) {
    mounting_ = std::move(mounting);
  }

 protected:
  // The next frame of the current pass, its `sequence` and stamps as the
  // source gave them.
  virtual ProducedItem next_raw(StageTimings& timings) = 0;
  // Back to the first frame of the source.
  virtual Status restart() = 0;
  bool loop_ = false;

 private:
  uint64_t next_sequence_ = 0;
  std::optional<codec::EncodedFrame::Mounting> mounting_;
  // Loop bookkeeping: stamps of the current pass and the offset added to them.
  int64_t stamp_offset_ns_ = 0;
  std::optional<int64_t> pass_first_stamp_;
  int64_t pass_last_stamp_ = 0;
  uint64_t pass_frames_ = 0;
};

// Why a frame was skipped, as a short key for counting by reason: the source
// messages carry stamps and paths that differ per frame.
std::string bad_frame_reason(const std::string& error);

// The producer for a configuration (its source, camera, codecs and loop). A
// failure means the source cannot be opened (no device, missing folder or
// file, unreadable recording).
Result<std::unique_ptr<FrameProducer>> open_producer(const AgentConfig& config);

// The decoded-frame path on its own, for sources the configuration does not
// name (tests): sharpness on colour, then encode_frame.
std::unique_ptr<FrameProducer> make_encoding_producer(
    std::function<Result<std::unique_ptr<FrameSource>>()> open_source,
    std::unique_ptr<FrameSource> first, const codec::FrameEncoding& encoding, std::string camera_id,
    bool loop);

}  // namespace rgbd::agent
