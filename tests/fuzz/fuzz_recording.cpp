// libFuzzer target for the agent's recording reader (sensor_agent/recording/):
// a recording file's bytes, opened with RecordingReader::open and read frame
// by frame with next() until the end, then once more after rewind().
//
// Input: [flags] [file bytes...]. flags bit 0: recompute every record's
// CRC-32 first (where its length fits the file), so that mutations reach the
// protobuf parsing and the conversions behind the checksum; without it they
// test the framing and the checksum check.
//
// Properties: nothing crashes or throws; open() and a damaged frame fail
// with a reason; reading always ends (every next() moves on, so at most one
// call per 8-byte record header); a rewind reads the same frames and
// failures again.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "sensor_agent/recording/recording.hpp"
#include "tests/fuzz/fuzz_util.hpp"

namespace {

constexpr size_t kPreambleBytes = 12;     // magic "RGBDREC\n" + format version
constexpr size_t kRecordHeaderBytes = 8;  // length + CRC-32

void fix_record_crcs(std::vector<uint8_t>& file) {
  size_t at = kPreambleBytes;
  while (at + kRecordHeaderBytes <= file.size()) {
    const uint32_t length = rgbd::fuzz::get_u32_le(&file[at]);
    if (length > file.size() - at - kRecordHeaderBytes) break;
    rgbd::fuzz::put_u32_le(&file[at + 4],
                           rgbd::fuzz::crc32(&file[at + kRecordHeaderBytes], length));
    at += kRecordHeaderBytes + length;
  }
}

// One pass over the frames: "F<sequence>" per frame, "E" per failure.
std::string read_all(rgbd::agent::RecordingReader& reader, size_t file_size) {
  std::string outcomes;
  const size_t max_calls = file_size / kRecordHeaderBytes + 2;
  for (size_t calls = 0;; ++calls) {
    RGBD_FUZZ_CHECK(calls <= max_calls, "next() does not reach the end: " + outcomes);
    auto next = reader.next();
    if (!next) {
      RGBD_FUZZ_CHECK(!next.error().empty(), "a damaged frame without a reason");
      outcomes += "E";
      continue;
    }
    if (!next->has_value()) break;
    outcomes += "F" + std::to_string((*next)->sequence);
  }
  // The end stays the end.
  auto after = reader.next();
  RGBD_FUZZ_CHECK(after.ok() && !after->has_value(), "next() after the end");
  return outcomes;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static rgbd::fuzz::MemFile file("fuzz_recording");
  if (size < 1) return 0;
  std::vector<uint8_t> bytes(data + 1, data + size);
  if ((data[0] & 1u) != 0) fix_record_crcs(bytes);
  const std::string& path = file.write(bytes.data(), bytes.size());

  auto reader = rgbd::agent::RecordingReader::open(path);
  if (!reader) {
    RGBD_FUZZ_CHECK(!reader.error().empty(), "open() failed without a reason");
    return 0;
  }
  const std::string first = read_all(**reader, bytes.size());
  RGBD_FUZZ_CHECK((*reader)->rewind().ok(), "rewind");
  const std::string second = read_all(**reader, bytes.size());
  RGBD_FUZZ_CHECK(first == second, first + " then " + second);
  return 0;
}
