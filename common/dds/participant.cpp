#include "common/dds/participant.hpp"

#include <set>
#include <utility>

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>

#include "common/dds/participant_impl.hpp"
#include "common/dds/shm_cleanup.hpp"
#include "common/logging.hpp"

namespace rgbd::dds {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

namespace detail {

ParticipantImpl::~ParticipantImpl() {
  // Endpoints normally went first (they own a reference to us); whatever is
  // left goes in the order Fast DDS requires: endpoints, topics, participant.
  participant_->delete_contained_entities();
  fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
}

Result<fdds::Topic*> ParticipantImpl::acquire_topic(const std::string& name,
                                                    fdds::TopicDataType* type) {
  fdds::TypeSupport support(type);  // owns `type` from here on
  const std::string type_name = support.get_type_name();
  std::lock_guard<std::mutex> lock(mutex_);
  auto known = types_.find(type_name);
  if (known == types_.end()) {
    if (support.register_type(participant_) != ReturnCode_t::RETCODE_OK) {
      return Result<fdds::Topic*>::failure("cannot register type " + type_name);
    }
    types_.emplace(type_name, support);
  }
  TopicUse& use = topics_[name];
  if (use.topic == nullptr) {
    use.topic = participant_->create_topic(name, type_name, fdds::TOPIC_QOS_DEFAULT);
    if (use.topic == nullptr) {
      topics_.erase(name);
      return Result<fdds::Topic*>::failure("cannot create topic " + name + " of " + type_name);
    }
  } else if (use.topic->get_type_name() != type_name) {
    return Result<fdds::Topic*>::failure("topic " + name + " already has type " +
                                         use.topic->get_type_name());
  }
  ++use.uses;
  return use.topic;
}

void ParticipantImpl::release_topic(fdds::Topic* topic) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto it = topics_.begin(); it != topics_.end(); ++it) {
    if (it->second.topic != topic) continue;
    if (--it->second.uses == 0) {
      participant_->delete_topic(topic);
      topics_.erase(it);
    }
    return;
  }
}

fdds::TypeSupport ParticipantImpl::type(const std::string& type_name) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = types_.find(type_name);
  return it == types_.end() ? fdds::TypeSupport() : it->second;
}

}  // namespace detail

namespace {

// Parse each profile file once per process: several participants (tests,
// a process with two roles) share the same profiles.
Status load_profiles_once(const std::string& xml_file) {
  static std::mutex mutex;
  static std::set<std::string> loaded;
  std::lock_guard<std::mutex> lock(mutex);
  if (loaded.count(xml_file) > 0) return Status::success();
  if (fdds::DomainParticipantFactory::get_instance()->load_XML_profiles_file(xml_file) !=
      ReturnCode_t::RETCODE_OK) {
    return Status::failure("cannot load DDS profiles from " + xml_file);
  }
  loaded.insert(xml_file);
  return Status::success();
}

}  // namespace

Participant::Participant(std::shared_ptr<detail::ParticipantImpl> impl, uint32_t domain_id)
    : impl_(std::move(impl)), domain_id_(domain_id) {}

Participant::~Participant() = default;

Result<std::unique_ptr<Participant>> Participant::create(const std::string& xml_file,
                                                         const std::string& profile,
                                                         uint32_t domain_id) {
  using R = Result<std::unique_ptr<Participant>>;
  // A process killed earlier may have left its shared memory behind.
  clean_zombie_shm_once();
  if (Status s = load_profiles_once(xml_file); !s) return R::failure(s.error());
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipant* participant =
      factory->create_participant_with_profile(static_cast<fdds::DomainId_t>(domain_id), profile);
  if (participant == nullptr) {
    return R::failure("cannot create DDS participant of profile '" + profile + "' from " +
                      xml_file + " on domain " + std::to_string(domain_id));
  }
  fdds::Publisher* publisher = participant->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  fdds::Subscriber* subscriber = participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (publisher == nullptr || subscriber == nullptr) {
    participant->delete_contained_entities();
    factory->delete_participant(participant);
    return R::failure("cannot create DDS publisher/subscriber");
  }
  get_logger("dds")->debug("participant '{}' on domain {}", profile, domain_id);
  auto impl = std::make_shared<detail::ParticipantImpl>(participant, publisher, subscriber);
  return R(std::unique_ptr<Participant>(new Participant(std::move(impl), domain_id)));
}

}  // namespace rgbd::dds
