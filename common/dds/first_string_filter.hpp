#pragma once

// Internal to rgbd_dds: the content filter class of
// ContentFilter::first_string_field.

namespace eprosima::fastdds::dds {
class DomainParticipant;
}

namespace rgbd::dds::detail {

inline constexpr const char* kFirstStringFilterClass = "RGBD_FIRST_STRING_EQUALS";

// Registers the filter class on `participant`, so that its readers can use
// it and its writers evaluate it for remote readers. Start-up thread.
bool register_first_string_filter(eprosima::fastdds::dds::DomainParticipant* participant);

}  // namespace rgbd::dds::detail
