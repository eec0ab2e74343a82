#include "sensor_agent/recording/recording.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <utility>

#include "common/checksum.hpp"
#include "common/logging.hpp"
#include "common/timing.hpp"
#include "rgbd_proto/rgbd_recording.pb.h"

// Format: idl/proto/rgbd_recording.proto (preamble, then length + CRC-32
// framed Record messages: header, frames, trailer).

namespace rgbd::agent {
namespace {

namespace pb = ::rgbd::recording;

constexpr std::array<char, 8> kMagic = {'R', 'G', 'B', 'D', 'R', 'E', 'C', '\n'};
constexpr uint32_t kFormatVersion = 1;
constexpr size_t kPreambleBytes = kMagic.size() + 4;
constexpr size_t kRecordHeaderBytes = 8;  // length + checksum
// A 640x480 frame is well under 1 MiB; anything near this cap is garbage in
// the length field, and rejecting it keeps a damaged file from making the
// reader allocate gigabytes.
constexpr uint32_t kMaxRecordBytes = 64u << 20;
// A trailer serialises to a few dozen bytes, so a larger last record cannot be
// one and is not read twice at open.
constexpr uint32_t kMaxTrailerBytes = 4096;

std::shared_ptr<spdlog::logger> logger() {
  return get_logger("agent.recording");
}

void put_u32(char* out, uint32_t v) {
  for (int i = 0; i < 4; ++i) out[i] = static_cast<char>(static_cast<uint8_t>(v >> (8 * i)));
}

uint32_t get_u32(const char* in) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= uint32_t{static_cast<uint8_t>(in[i])} << (8 * i);
  return v;
}

std::string errno_text() {
  return std::strerror(errno);
}

// --- conversions -------------------------------------------------------------

pb::ColorCodec to_proto(codec::ColorCodec c) {
  switch (c) {
    case codec::ColorCodec::kJpeg:
      return pb::COLOR_CODEC_JPEG;
  }
  return pb::COLOR_CODEC_UNSPECIFIED;
}

pb::DepthCodec to_proto(codec::DepthCodec c) {
  switch (c) {
    case codec::DepthCodec::kPng16:
      return pb::DEPTH_CODEC_PNG16;
    case codec::DepthCodec::kZstd:
      return pb::DEPTH_CODEC_ZSTD;
    case codec::DepthCodec::kRvl:
      return pb::DEPTH_CODEC_RVL;
  }
  return pb::DEPTH_CODEC_UNSPECIFIED;
}

// proto3 enums are open: a file from a newer agent (or a damaged one) can hold
// any number, which must not be cast into our enum unchecked.
Result<codec::ColorCodec> from_proto_color(int value) {
  switch (value) {
    case pb::COLOR_CODEC_JPEG:
      return codec::ColorCodec::kJpeg;
    default:
      return Result<codec::ColorCodec>::failure("unknown colour codec value " +
                                                std::to_string(value));
  }
}

Result<codec::DepthCodec> from_proto_depth(int value) {
  switch (value) {
    case pb::DEPTH_CODEC_PNG16:
      return codec::DepthCodec::kPng16;
    case pb::DEPTH_CODEC_ZSTD:
      return codec::DepthCodec::kZstd;
    case pb::DEPTH_CODEC_RVL:
      return codec::DepthCodec::kRvl;
    default:
      return Result<codec::DepthCodec>::failure("unknown depth codec value " +
                                                std::to_string(value));
  }
}

void to_proto(const CameraIntrinsics& in, pb::CameraIntrinsics* out) {
  out->set_width(in.width);
  out->set_height(in.height);
  out->set_fx(in.fx);
  out->set_fy(in.fy);
  out->set_cx(in.cx);
  out->set_cy(in.cy);
  out->clear_distortion();
  for (double d : in.distortion) out->add_distortion(d);
  out->set_depth_units_per_metre(in.depth_units_per_metre);
}

// Copies the fields as they are: judging whether the intrinsics make sense is
// decode_frame's job, the recording only has to give back what was written.
Result<CameraIntrinsics> from_proto(const pb::CameraIntrinsics& in) {
  CameraIntrinsics out;
  if (in.distortion_size() != static_cast<int>(out.distortion.size()))
    return Result<CameraIntrinsics>::failure("camera has " + std::to_string(in.distortion_size()) +
                                             " distortion coefficients, expected 5");
  out.width = in.width();
  out.height = in.height();
  out.fx = in.fx();
  out.fy = in.fy();
  out.cx = in.cx();
  out.cy = in.cy();
  for (size_t i = 0; i < out.distortion.size(); ++i)
    out.distortion[i] = in.distortion(static_cast<int>(i));
  out.depth_units_per_metre = in.depth_units_per_metre();
  return out;
}

void to_proto(const codec::EncodedFrame& in, pb::Frame* out) {
  out->set_sequence(in.sequence);
  out->set_stamp_ns(in.stamp_ns);
  out->set_depth_stamp_ns(in.depth_stamp_ns);
  out->set_camera_id(in.camera_id);
  to_proto(in.camera, out->mutable_camera());
  out->set_color_codec(to_proto(in.color_codec));
  out->set_color(in.color.data(), in.color.size());
  out->set_depth_codec(to_proto(in.depth_codec));
  out->set_depth(in.depth.data(), in.depth.size());
  out->set_sharpness(in.sharpness);
}

Result<codec::EncodedFrame> from_proto(const pb::Frame& in) {
  using R = Result<codec::EncodedFrame>;
  const std::string which = "frame " + std::to_string(in.sequence()) + ": ";
  if (!in.has_camera()) return R::failure(which + "no camera intrinsics");
  auto camera = from_proto(in.camera());
  if (!camera) return R::failure(which + camera.error());
  auto color_codec = from_proto_color(in.color_codec());
  if (!color_codec) return R::failure(which + color_codec.error());
  auto depth_codec = from_proto_depth(in.depth_codec());
  if (!depth_codec) return R::failure(which + depth_codec.error());
  codec::EncodedFrame out;
  out.sequence = in.sequence();
  out.stamp_ns = in.stamp_ns();
  out.depth_stamp_ns = in.depth_stamp_ns();
  out.camera_id = in.camera_id();
  out.camera = *camera;
  out.color_codec = *color_codec;
  out.color.assign(in.color().begin(), in.color().end());
  out.depth_codec = *depth_codec;
  out.depth.assign(in.depth().begin(), in.depth().end());
  out.sharpness = in.sharpness();
  return out;
}

// --- raw I/O -------------------------------------------------------------------

Status write_all(int fd, const char* data, size_t size) {
  while (size > 0) {
    const ssize_t n = ::write(fd, data, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      return Status::failure(errno_text());
    }
    data += n;
    size -= static_cast<size_t>(n);
  }
  return Status::success();
}

// Reads exactly size bytes at offset; the reason when it cannot (the file
// may have shrunk since it was opened).
Status read_at(int fd, uint64_t offset, char* out, size_t size) {
  while (size > 0) {
    const ssize_t n = ::pread(fd, out, size, static_cast<off_t>(offset));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return Status::failure(errno_text());
    if (n == 0) return Status::failure("unexpected end of file");
    out += n;
    size -= static_cast<size_t>(n);
    offset += static_cast<uint64_t>(n);
  }
  return Status::success();
}

// Makes a rename durable: the new directory entry is only on disk once the
// directory itself is synced.
void sync_parent_directory(const std::string& path) {
  std::string dir = std::filesystem::path(path).parent_path().string();
  if (dir.empty()) dir = ".";
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0 || ::fsync(fd) != 0)
    logger()->warn("cannot sync directory '{}' after renaming the recording: {}", dir,
                   errno_text());
  if (fd >= 0) ::close(fd);
}

}  // namespace

// --- writer ----------------------------------------------------------------------

struct RecordingWriter::Impl {
  enum class State { kOpen, kClosed, kFailed };

  std::string path;
  std::string partial_path;
  int fd = -1;
  State state = State::kOpen;
  std::string failure;  // the write error that put the writer in kFailed
  uint64_t frames = 0;
  uint64_t bytes = 0;
  pb::Record record;   // reused: keeps its buffers between frames
  std::string buffer;  // record header + payload, one write per record

  ~Impl() {
    if (fd >= 0) ::close(fd);
  }

  // A record too large to be read back is refused without touching the file;
  // a failed write leaves a torn record, so the writer stops there.
  Status write_record() {
    const size_t size = record.ByteSizeLong();
    if (size > kMaxRecordBytes) {
      record.Clear();  // or the reused message would hold on to the huge frame
      return Status::failure("record of " + std::to_string(size) + " bytes exceeds the " +
                             std::to_string(kMaxRecordBytes) + "-byte limit");
    }
    buffer.resize(kRecordHeaderBytes + size);
    char* payload = buffer.data() + kRecordHeaderBytes;
    if (!record.SerializeToArray(payload, static_cast<int>(size)))
      return fail("cannot serialise record");
    put_u32(buffer.data(), static_cast<uint32_t>(size));
    put_u32(buffer.data() + 4, crc32(payload, size));
    return write_raw(buffer.data(), buffer.size());
  }

  Status write_raw(const char* data, size_t size) {
    Status s = write_all(fd, data, size);
    if (!s) return fail("write to '" + partial_path + "' failed: " + s.error());
    bytes += size;
    return Status::success();
  }

  // Records the failure; later writes are refused with it.
  void mark_failed(std::string reason) {
    state = State::kFailed;
    failure = std::move(reason);
  }
  Status fail(std::string reason) {
    mark_failed(reason);
    return Status::failure(std::move(reason));
  }

  Status not_open() const {
    if (state == State::kClosed)
      return Status::failure("recording '" + path + "' is already closed");
    return Status::failure("recording '" + path + "' failed (" + failure +
                           "); the frames written before are in '" + partial_path + "'");
  }
};

Result<std::unique_ptr<RecordingWriter>> RecordingWriter::create(const std::string& path,
                                                                 const RecordingInfo& info) {
  using R = Result<std::unique_ptr<RecordingWriter>>;
  if (path.empty()) return R::failure("recording path is empty");
  std::unique_ptr<RecordingWriter> writer(new RecordingWriter());
  writer->impl_ = std::make_unique<Impl>();
  Impl& impl = *writer->impl_;
  impl.path = path;
  impl.partial_path = path + ".partial";

  std::error_code ec;
  if (std::filesystem::exists(impl.partial_path, ec))
    logger()->warn("overwriting '{}', left behind by a recording that did not finish",
                   impl.partial_path);
  impl.fd = ::open(impl.partial_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (impl.fd < 0) return R::failure("cannot create '" + impl.partial_path + "': " + errno_text());

  const auto give_up = [&](const std::string& reason) {
    ::close(impl.fd);
    impl.fd = -1;
    ::unlink(impl.partial_path.c_str());
    return R::failure(reason);
  };

  std::array<char, kPreambleBytes> preamble{};
  std::memcpy(preamble.data(), kMagic.data(), kMagic.size());
  put_u32(preamble.data() + kMagic.size(), kFormatVersion);
  if (Status s = impl.write_raw(preamble.data(), preamble.size()); !s) return give_up(s.error());

  pb::Header* header = impl.record.mutable_header();
  header->set_format_version(kFormatVersion);
  header->set_camera_id(info.camera_id);
  header->set_source(info.source);
  header->set_created_unix_ns(info.created_unix_ns != 0 ? info.created_unix_ns : unix_time_ns());
  if (info.camera) to_proto(*info.camera, header->mutable_camera());
  if (Status s = impl.write_record(); !s) return give_up(s.error());
  return writer;
}

RecordingWriter::~RecordingWriter() {
  if (impl_ && impl_->fd >= 0) {
    if (Status s = close(); !s) logger()->error("closing the recording: {}", s.error());
  }
}

Status RecordingWriter::append(const codec::EncodedFrame& frame) {
  if (impl_->state != Impl::State::kOpen) return impl_->not_open();
  to_proto(frame, impl_->record.mutable_frame());
  Status s = impl_->write_record();
  if (!s) return Status::failure("frame " + std::to_string(frame.sequence) + ": " + s.error());
  ++impl_->frames;
  return Status::success();
}

Status RecordingWriter::close() {
  Impl& impl = *impl_;
  if (impl.state == Impl::State::kClosed) return Status::success();
  // On any failure the frames are worth more than the trailer: the .partial
  // stays, readable without it.
  const auto give_up = [&impl] {
    if (impl.fd >= 0) ::close(impl.fd);
    impl.fd = -1;
    return impl.not_open();
  };
  if (impl.state == Impl::State::kFailed) return give_up();

  pb::Trailer* trailer = impl.record.mutable_trailer();
  trailer->set_frame_count(impl.frames);
  trailer->set_closed_unix_ns(unix_time_ns());
  if (Status s = impl.write_record(); !s) {
    if (impl.state != Impl::State::kFailed) impl.mark_failed(s.error());
    return give_up();
  }
  // Without the fsync a power cut after the rename could leave the final
  // name pointing at an empty or half-written file.
  if (::fsync(impl.fd) != 0) {
    impl.mark_failed("cannot sync '" + impl.partial_path + "': " + errno_text());
    return give_up();
  }
  const int fd = impl.fd;
  impl.fd = -1;
  if (::close(fd) != 0) {
    impl.mark_failed("cannot close '" + impl.partial_path + "': " + errno_text());
    return give_up();
  }
  if (std::rename(impl.partial_path.c_str(), impl.path.c_str()) != 0) {
    impl.mark_failed("cannot rename '" + impl.partial_path + "' to '" + impl.path +
                     "': " + errno_text());
    return give_up();
  }
  sync_parent_directory(impl.path);
  impl.state = Impl::State::kClosed;
  return Status::success();
}

uint64_t RecordingWriter::frames_written() const {
  return impl_->frames;
}

uint64_t RecordingWriter::bytes_written() const {
  return impl_->bytes;
}

// --- reader ----------------------------------------------------------------------

struct RecordingReader::Impl {
  // What reading one record at an offset gave.
  enum class Outcome {
    kRecord,   // `record` holds it; `next_offset` is past it
    kEnd,      // the offset is the end of the file
    kDamaged,  // checksum or content bad, but its length is plausible: go on at `next_offset`
    kFatal,    // truncated or implausible length: nothing after it can be trusted
  };

  std::string path;
  int fd = -1;
  uint64_t file_size = 0;
  uint64_t first_frame_offset = 0;
  uint64_t offset = 0;
  bool ended = false;
  RecordingInfo info;
  pb::Record record;
  std::string payload;
  uint64_t next_offset = 0;
  std::string error;

  ~Impl() {
    if (fd >= 0) ::close(fd);
  }

  Outcome read_record(uint64_t at) {
    const std::string where = "'" + path + "', record at byte " + std::to_string(at) + ": ";
    if (at == file_size) return Outcome::kEnd;
    const uint64_t remaining = file_size - at;
    if (remaining < kRecordHeaderBytes) {
      error = where + "truncated (" + std::to_string(remaining) + " bytes left of an " +
              std::to_string(kRecordHeaderBytes) + "-byte record header)";
      return Outcome::kFatal;
    }
    char head[kRecordHeaderBytes];
    if (Status s = read_at(fd, at, head, sizeof(head)); !s) {
      error = where + "cannot read record header: " + s.error();
      return Outcome::kFatal;
    }
    const uint32_t length = get_u32(head);
    const uint32_t checksum = get_u32(head + 4);
    if (length > kMaxRecordBytes) {
      error = where + "implausible length " + std::to_string(length) + " (limit " +
              std::to_string(kMaxRecordBytes) + ")";
      return Outcome::kFatal;
    }
    if (length > remaining - kRecordHeaderBytes) {
      error = where + "truncated (length " + std::to_string(length) + ", " +
              std::to_string(remaining - kRecordHeaderBytes) + " bytes left)";
      return Outcome::kFatal;
    }
    payload.resize(length);
    if (Status s = read_at(fd, at + kRecordHeaderBytes, payload.data(), length); !s) {
      error = where + "cannot read payload: " + s.error();
      return Outcome::kFatal;
    }
    next_offset = at + kRecordHeaderBytes + length;
    if (crc32(payload.data(), payload.size()) != checksum) {
      error = where + "checksum mismatch";
      return Outcome::kDamaged;
    }
    if (!record.ParseFromString(payload)) {
      error = where + "unparsable record";
      return Outcome::kDamaged;
    }
    if (record.body_case() == pb::Record::BODY_NOT_SET) {
      error = where + "empty record";
      return Outcome::kDamaged;
    }
    return Outcome::kRecord;
  }

  // Finds the trailer by hopping over record headers only; a crashed
  // recording has none and keeps frame_count 0.
  void find_trailer() {
    uint64_t at = first_frame_offset;
    uint64_t last = std::numeric_limits<uint64_t>::max();
    uint32_t last_length = 0;
    while (file_size - at >= kRecordHeaderBytes) {
      char head[kRecordHeaderBytes];
      if (!read_at(fd, at, head, sizeof(head))) break;
      const uint32_t length = get_u32(head);
      if (length > kMaxRecordBytes || length > file_size - at - kRecordHeaderBytes) break;
      last = at;
      last_length = length;
      at += kRecordHeaderBytes + length;
    }
    if (last == std::numeric_limits<uint64_t>::max() || last_length > kMaxTrailerBytes) return;
    if (read_record(last) == Outcome::kRecord && record.has_trailer()) {
      info.complete = true;
      info.frame_count = record.trailer().frame_count();
    }
  }
};

Result<std::unique_ptr<RecordingReader>> RecordingReader::open(const std::string& path) {
  using R = Result<std::unique_ptr<RecordingReader>>;
  std::unique_ptr<RecordingReader> reader(new RecordingReader());
  reader->impl_ = std::make_unique<Impl>();
  Impl& impl = *reader->impl_;
  impl.path = path;

  impl.fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (impl.fd < 0) return R::failure("cannot open recording '" + path + "': " + errno_text());
  struct stat st {};
  if (::fstat(impl.fd, &st) != 0)
    return R::failure("cannot stat recording '" + path + "': " + errno_text());
  if (!S_ISREG(st.st_mode)) return R::failure("'" + path + "' is not a regular file");
  impl.file_size = static_cast<uint64_t>(st.st_size);

  const std::string not_recording = "'" + path + "' is not an RGB-D recording: ";
  if (impl.file_size < kPreambleBytes)
    return R::failure(not_recording + "only " + std::to_string(impl.file_size) +
                      " bytes, shorter than the file header");
  std::array<char, kPreambleBytes> preamble{};
  if (Status s = read_at(impl.fd, 0, preamble.data(), preamble.size()); !s)
    return R::failure("cannot read recording '" + path + "': " + s.error());
  if (std::memcmp(preamble.data(), kMagic.data(), kMagic.size()) != 0)
    return R::failure(not_recording + "wrong magic");
  const uint32_t version = get_u32(preamble.data() + kMagic.size());
  if (version != kFormatVersion)
    return R::failure("'" + path + "' is recording format version " + std::to_string(version) +
                      ", this build reads version " + std::to_string(kFormatVersion));

  const Impl::Outcome outcome = impl.read_record(kPreambleBytes);
  if (outcome == Impl::Outcome::kEnd)
    return R::failure("'" + path + "' has no header record (recording cut short?)");
  if (outcome != Impl::Outcome::kRecord) return R::failure("damaged header: " + impl.error);
  if (!impl.record.has_header())
    return R::failure(not_recording + "the first record is not a header");
  const pb::Header& header = impl.record.header();
  if (header.format_version() != kFormatVersion)
    return R::failure("'" + path + "': header says format version " +
                      std::to_string(header.format_version()) + ", the file says " +
                      std::to_string(kFormatVersion));
  impl.info.camera_id = header.camera_id();
  impl.info.source = header.source();
  impl.info.created_unix_ns = header.created_unix_ns();
  if (header.has_camera()) {
    auto camera = from_proto(header.camera());
    if (!camera) return R::failure("'" + path + "': header: " + camera.error());
    impl.info.camera = *camera;
  }
  impl.first_frame_offset = impl.next_offset;
  impl.offset = impl.first_frame_offset;
  impl.find_trailer();
  return reader;
}

RecordingReader::~RecordingReader() = default;

const RecordingInfo& RecordingReader::info() const {
  return impl_->info;
}

Result<std::optional<codec::EncodedFrame>> RecordingReader::next() {
  using R = Result<std::optional<codec::EncodedFrame>>;
  Impl& impl = *impl_;
  if (impl.ended) return std::optional<codec::EncodedFrame>();
  switch (impl.read_record(impl.offset)) {
    case Impl::Outcome::kEnd:
      impl.ended = true;
      return std::optional<codec::EncodedFrame>();
    case Impl::Outcome::kFatal:
      impl.ended = true;
      return R::failure(impl.error);
    case Impl::Outcome::kDamaged:
      impl.offset = impl.next_offset;
      return R::failure(impl.error);
    case Impl::Outcome::kRecord:
      break;
  }
  const uint64_t at = impl.offset;
  impl.offset = impl.next_offset;
  const std::string where = "'" + impl.path + "', record at byte " + std::to_string(at) + ": ";
  switch (impl.record.body_case()) {
    case pb::Record::kTrailer:
      impl.ended = true;
      if (impl.offset != impl.file_size)
        logger()->warn("{}{} bytes after the trailer ignored", where, impl.file_size - impl.offset);
      return std::optional<codec::EncodedFrame>();
    case pb::Record::kHeader:
      return R::failure(where + "unexpected second header");
    case pb::Record::kFrame: {
      auto frame = from_proto(impl.record.frame());
      if (!frame) return R::failure(where + frame.error());
      return std::optional<codec::EncodedFrame>(std::move(*frame));
    }
    case pb::Record::BODY_NOT_SET:
      break;
  }
  return R::failure(where + "empty record");
}

Status RecordingReader::rewind() {
  impl_->offset = impl_->first_frame_offset;
  impl_->ended = false;
  return Status::success();
}

}  // namespace rgbd::agent
