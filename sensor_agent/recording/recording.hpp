#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "common/camera.hpp"
#include "common/codecs/encoded_frame.hpp"
#include "common/result.hpp"

namespace rgbd::agent {

// What a recording says about itself (the file's header message).
struct RecordingInfo {
  std::string camera_id;
  std::string source;  // what the agent recorded from, e.g. "tum:/data/fr1_xyz"
  int64_t created_unix_ns = 0;
  uint64_t frame_count = 0;  // frames in the file; 0 while being written
  // The intrinsics the agent streams with, when known before the first frame;
  // every frame carries its own as well.
  std::optional<CameraIntrinsics> camera;
  // Reader only: the file ends with a trailer (the writer closed it). A
  // recording cut short by a crash reads fine but has frame_count 0.
  bool complete = false;
};

// Writes the agent's compressed frames to a recording file (idl/proto/
// rgbd_recording.proto), as they went on the wire. Writes to FILE.partial
// and renames on close(), so a crash never leaves a half file under the final
// name. One thread.
//
// create() takes created_unix_ns 0 as "now". After a failed write the writer
// refuses further appends and close() leaves FILE.partial where it is: what it
// holds up to the failure is still a readable (trailerless) recording.
class RecordingWriter {
 public:
  static Result<std::unique_ptr<RecordingWriter>> create(const std::string& path,
                                                         const RecordingInfo& info);
  ~RecordingWriter();  // closes if still open (errors logged)
  RecordingWriter(const RecordingWriter&) = delete;
  RecordingWriter& operator=(const RecordingWriter&) = delete;

  Status append(const codec::EncodedFrame& frame);
  // Flushes, writes the trailer with the frame count, renames into place.
  Status close();
  uint64_t frames_written() const;
  uint64_t bytes_written() const;

 private:
  RecordingWriter() = default;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Reads a recording frame by frame. A damaged record (bad length, bad
// checksum, unparsable) is reported as an error for that frame; the reader
// resynchronises when it can, otherwise ends. One thread.
class RecordingReader {
 public:
  // Fails with a clear message on a missing file or one that is not a
  // recording (wrong magic or version).
  static Result<std::unique_ptr<RecordingReader>> open(const std::string& path);
  ~RecordingReader();
  RecordingReader(const RecordingReader&) = delete;
  RecordingReader& operator=(const RecordingReader&) = delete;

  const RecordingInfo& info() const;

  // The next frame; nullopt at the end; failure for a damaged frame (the
  // caller counts it and calls next() again).
  Result<std::optional<codec::EncodedFrame>> next();
  // Back to the first frame (for looping replays).
  Status rewind();

 private:
  RecordingReader() = default;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rgbd::agent
