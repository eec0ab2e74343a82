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
//
// It also keeps the type's TypeObject (fastddsgen -typeobject, which the
// SQL content filter needs locally) out of discovery: Fast DDS 2.9.1
// segfaulted in TypeObjectFactory::get_sequence_identifier while building a
// dynamic type from a remote reader's TypeObject (PDP::
// check_and_notify_type_discovery), in the first map_query against a
// map_server. Endpoints match by type name as before.
template <typename PubSubType>
class CheckedType : public PubSubType {
 public:
  CheckedType() {
    this->auto_fill_type_object(false);
    this->auto_fill_type_information(false);
  }

  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    try {
      return PubSubType::deserialize(payload, data);
    } catch (const std::exception&) {
      return false;
    }
  }
};

}  // namespace rgbd::dds::detail
