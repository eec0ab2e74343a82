#pragma once

#include <exception>

#include <fastdds/rtps/common/SerializedPayload.h>

namespace rgbd::dds::detail {

// A fastddsgen type support whose deserialize() never throws. The generated
// code catches only Fast CDR's NotEnoughMemoryException; any other
// exception (BadParamException for a first byte other than 0 or a boolean
// other than 0 or 1, std::bad_alloc, ...) leaves it, goes through Fast DDS's
// take() and out of the listener into its receive thread: one malformed
// sample from anyone on the domain terminated the process (found by
// fuzz_frame_message). Returning false instead makes Fast DDS drop the
// sample (2.9: ReadTakeCommand removes it from the history). Every
// Publisher and Subscriber registers its type through this.
template <typename PubSubType>
class CheckedType : public PubSubType {
 public:
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    try {
      return PubSubType::deserialize(payload, data);
    } catch (const std::exception&) {
      return false;
    }
  }
};

}  // namespace rgbd::dds::detail
