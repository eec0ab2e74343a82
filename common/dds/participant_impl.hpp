#pragma once

// Internal to rgbd_dds: the Fast DDS entities one Participant owns.

#include <map>
#include <mutex>
#include <string>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include "common/result.hpp"

namespace rgbd::dds::detail {

class ParticipantImpl {
 public:
  ParticipantImpl(eprosima::fastdds::dds::DomainParticipant* participant,
                  eprosima::fastdds::dds::Publisher* publisher,
                  eprosima::fastdds::dds::Subscriber* subscriber)
      : participant_(participant), publisher_(publisher), subscriber_(subscriber) {}
  ~ParticipantImpl();
  ParticipantImpl(const ParticipantImpl&) = delete;
  ParticipantImpl& operator=(const ParticipantImpl&) = delete;

  // The topic `name` of `type` (registered once per type name; topics are
  // shared by the endpoints of this participant). Takes ownership of
  // `type`. Any thread.
  Result<eprosima::fastdds::dds::Topic*> acquire_topic(const std::string& name,
                                                       eprosima::fastdds::dds::TopicDataType* type);
  // Drops one use of `topic`; the last deletes it. Any thread.
  void release_topic(eprosima::fastdds::dds::Topic* topic);
  // The registered type support of `type_name` (for createData()).
  eprosima::fastdds::dds::TypeSupport type(const std::string& type_name);

  eprosima::fastdds::dds::DomainParticipant* participant() const { return participant_; }
  eprosima::fastdds::dds::Publisher* publisher() const { return publisher_; }
  eprosima::fastdds::dds::Subscriber* subscriber() const { return subscriber_; }
  // Serializes entity creation and deletion on this participant.
  std::mutex& mutex() { return mutex_; }

 private:
  struct TopicUse {
    eprosima::fastdds::dds::Topic* topic = nullptr;
    int uses = 0;
  };
  eprosima::fastdds::dds::DomainParticipant* participant_;
  eprosima::fastdds::dds::Publisher* publisher_;
  eprosima::fastdds::dds::Subscriber* subscriber_;
  std::mutex mutex_;
  std::map<std::string, TopicUse> topics_;                            // guarded by mutex_
  std::map<std::string, eprosima::fastdds::dds::TypeSupport> types_;  // guarded by mutex_
};

}  // namespace rgbd::dds::detail
