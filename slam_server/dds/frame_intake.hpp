#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>

#include "common/camera.hpp"
#include "common/codecs/encoded_frame.hpp"
#include "common/result.hpp"
#include "common/types.hpp"

namespace rgbd::slam {

// Why a frame from the wire was refused. The names are the keys of the
// status topic's rejection counters: stable, snake_case.
namespace reject {
inline constexpr const char* kUnknownCodec = "unknown_codec";
inline constexpr const char* kBadIntrinsics = "bad_intrinsics";
inline constexpr const char* kCameraChanged = "camera_changed";
inline constexpr const char* kDuplicateSeq = "duplicate_seq";
inline constexpr const char* kOutOfOrderSeq = "out_of_order_seq";
inline constexpr const char* kCorruptColor = "corrupt_color";
inline constexpr const char* kCorruptDepth = "corrupt_depth";
inline constexpr const char* kStaleStream = "stale_stream";  // from an agent run that was replaced
inline constexpr const char* kBadMounting = "bad_mounting";  // the robot's mounting is unusable
inline constexpr const char* kBadAccelerometer =
    "bad_accelerometer";  // not finite, or > 1000 m/s^2
}  // namespace reject

// The gate between the wire and the SLAM core: checks the sequence number
// against what came before, the intrinsics against the stream's first frame,
// decodes, and counts every refusal by reason. Nothing here trusts the
// sender. No DDS; one thread.
//
// Streams: every agent run sends its own stream id. A frame with a new id
// (a restarted agent) starts a new stream: the sequence numbers start over,
// the camera must stay the same (it is the same map). Frames of an earlier
// stream that arrive afterwards are refused as stale.
class FrameIntake {
 public:
  struct Rejection {
    std::string reason;  // one of reject::k*
    std::string detail;  // for the log
  };

  // A frame the conversion from the message already refused; its sequence
  // number still counts as seen.
  void reject(uint64_t seq, const std::string& reason);
  // Checks and decodes one frame; the decoded frame, or the rejection (also
  // counted). The first accepted frame fixes the stream's camera.
  Result<RgbdFrame> admit(const codec::EncodedFrame& frame, Rejection* rejection);

  // The stream's camera once a frame was accepted.
  const std::optional<CameraIntrinsics>& camera() const { return camera_; }
  uint64_t accepted() const { return accepted_; }
  // Sequence numbers skipped by the sender or lost on the way.
  uint64_t missing() const { return missing_; }
  // The sender announced its last sequence number and the wait for the rest
  // is over: frames after the last one seen never came and count as missing
  // (a gap at the end is otherwise invisible).
  void close_stream(uint64_t announced_last_seq);
  uint64_t rejected_total() const;
  const std::map<std::string, uint64_t>& rejected() const { return rejected_; }
  // Highest sequence number seen (accepted or refused after the order
  // check) in the current stream; nullopt before the first.
  std::optional<uint64_t> last_seq() const { return last_seq_; }
  // The current stream's id (0 for frames that carry none) and how many
  // streams were seen.
  uint64_t stream_id() const { return stream_id_; }
  uint64_t streams() const { return streams_; }

 private:
  Result<RgbdFrame> refuse(const char* reason, std::string detail, Rejection* rejection);
  void note_seen(uint64_t seq);

  std::optional<CameraIntrinsics> camera_;
  std::optional<uint64_t> last_seq_;
  uint64_t stream_id_ = 0;
  uint64_t streams_ = 0;
  std::set<uint64_t> past_streams_;
  uint64_t accepted_ = 0;
  uint64_t missing_ = 0;
  std::map<std::string, uint64_t> rejected_;
};

}  // namespace rgbd::slam
