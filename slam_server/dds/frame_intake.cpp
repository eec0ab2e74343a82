#include "slam_server/dds/frame_intake.hpp"

#include <utility>

namespace rgbd::slam {

namespace {

bool same_camera(const CameraIntrinsics& a, const CameraIntrinsics& b) {
  return a.width == b.width && a.height == b.height && a.fx == b.fx && a.fy == b.fy &&
         a.cx == b.cx && a.cy == b.cy && a.distortion == b.distortion &&
         a.depth_units_per_metre == b.depth_units_per_metre;
}

}  // namespace

void FrameIntake::note_seen(uint64_t seq) {
  if (last_seq_ && seq <= *last_seq_) return;
  if (last_seq_) missing_ += seq - *last_seq_ - 1;
  last_seq_ = seq;
}

void FrameIntake::close_stream(uint64_t announced_last_seq) {
  if (!last_seq_ || announced_last_seq <= *last_seq_) return;
  missing_ += announced_last_seq - *last_seq_;
  last_seq_ = announced_last_seq;
}

void FrameIntake::reject(uint64_t seq, const std::string& reason) {
  ++rejected_[reason];
  note_seen(seq);
}

Result<RgbdFrame> FrameIntake::refuse(const char* reason, std::string detail,
                                      Rejection* rejection) {
  ++rejected_[reason];
  if (rejection) *rejection = {reason, detail};
  return Result<RgbdFrame>::failure(std::move(detail));
}

Result<RgbdFrame> FrameIntake::admit(const codec::EncodedFrame& frame, Rejection* rejection) {
  const std::string which = "frame " + std::to_string(frame.sequence) + ": ";
  if (streams_ == 0 || frame.stream_id != stream_id_) {
    if (past_streams_.count(frame.stream_id) > 0) {
      return refuse(reject::kStaleStream, which + "from a stream that was replaced", rejection);
    }
    if (streams_ > 0) past_streams_.insert(stream_id_);
    stream_id_ = frame.stream_id;
    ++streams_;
    last_seq_.reset();
  }
  if (last_seq_) {
    if (frame.sequence == *last_seq_) {
      return refuse(reject::kDuplicateSeq, which + "duplicate sequence number", rejection);
    }
    if (frame.sequence < *last_seq_) {
      return refuse(reject::kOutOfOrderSeq,
                    which + "arrived after frame " + std::to_string(*last_seq_), rejection);
    }
  }
  // A frame refused below still counts as seen, so it is not also missing.
  note_seen(frame.sequence);
  if (Status valid = frame.camera.validate(); !valid) {
    return refuse(reject::kBadIntrinsics, which + valid.error(), rejection);
  }
  if (camera_ && !same_camera(*camera_, frame.camera)) {
    return refuse(reject::kCameraChanged, which + "intrinsics differ from the stream's first frame",
                  rejection);
  }
  if (!frame.mounting_error.empty())
    return refuse(reject::kBadMounting, which + frame.mounting_error, rejection);
  if (frame.specific_force_cam &&
      (!frame.specific_force_cam->allFinite() || frame.specific_force_cam->norm() > 1000.0))
    return refuse(reject::kBadAccelerometer,
                  which + "accelerometer reading not finite or above 1000 m/s^2", rejection);
  codec::DecodeFailure part = codec::DecodeFailure::kNone;
  auto decoded = codec::decode_frame(frame, &part);
  if (!decoded) {
    const char* reason = part == codec::DecodeFailure::kColor   ? reject::kCorruptColor
                         : part == codec::DecodeFailure::kDepth ? reject::kCorruptDepth
                                                                : reject::kBadIntrinsics;
    return refuse(reason, decoded.error(), rejection);
  }
  if (!camera_) camera_ = frame.camera;
  ++accepted_;
  return decoded;
}

uint64_t FrameIntake::rejected_total() const {
  uint64_t n = 0;
  for (const auto& [reason, count] : rejected_) n += count;
  return n;
}

}  // namespace rgbd::slam
