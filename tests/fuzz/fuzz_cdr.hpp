#pragma once

// CDR payloads for the fuzz targets that start from DDS samples: the bytes
// as Fast DDS hands them to a type's deserialize(), and back.

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include <fastdds/rtps/common/SerializedPayload.h>

#include "common/dds/checked_type.hpp"
#include "tests/fuzz/fuzz_util.hpp"

namespace rgbd::fuzz {

// Deserializes a sample as a DataReader of this project does: with the
// type support its Subscriber registers (CheckedType over the generated
// one). The payload is exactly the input (first four bytes: the
// encapsulation header), so that ASan sees any read past it. False when the
// type refuses the bytes; anything thrown propagates and is a finding (Fast
// DDS does not catch it either).
template <typename PubSubType, typename Message>
bool deserialize(const uint8_t* data, size_t size, Message* out) {
  eprosima::fastrtps::rtps::SerializedPayload_t payload(
      static_cast<uint32_t>(std::max<size_t>(size, 1)));
  if (size > 0) std::memcpy(payload.data, data, size);
  payload.length = static_cast<uint32_t>(size);
  rgbd::dds::detail::CheckedType<PubSubType> type;
  return type.deserialize(&payload, out);
}

// Serializes a message as a DataWriter does (size from the type's size
// provider, then serialize()); aborts when that fails, because the code under
// test produced the message for a writer.
template <typename PubSubType, typename Message>
std::vector<uint8_t> serialize(const Message& message) {
  PubSubType type;
  Message copy = message;  // the API takes non-const pointers
  const uint32_t size = type.getSerializedSizeProvider(&copy)();
  eprosima::fastrtps::rtps::SerializedPayload_t payload(size);
  if (!type.serialize(&copy, &payload)) fail("serialize() failed for", type.getName());
  return std::vector<uint8_t>(payload.data, payload.data + payload.length);
}

}  // namespace rgbd::fuzz
