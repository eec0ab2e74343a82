#include "common/dds/participant.hpp"

#include <atomic>
#include <cmath>
#include <memory>
#include <random>
#include <set>
#include <utility>

#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/test_UDPv4TransportDescriptor.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>

#include "common/dds/first_string_filter.hpp"
#include "common/dds/participant_impl.hpp"
#include "common/dds/shm_cleanup.hpp"
#include "common/logging.hpp"

namespace rgbd::dds {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

namespace detail {

// The drop decision of the test loss, shared by the transport's filter (any
// sending thread: user writes, heartbeat and resend events, acknack replies)
// and the counts the participant reports.
class TestLoss {
 public:
  explicit TestLoss(double percent) : probability_(percent / 100.0) {}

  bool drop(const uint8_t* buffer, uint32_t length) {
    uint64_t data = 0;
    const Kind kind = classify(buffer, length, &data);
    if (kind == Kind::kBuiltin) return false;
    data_submessages_ += data;
    bool dropped = false;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      dropped = uniform_(engine_) < probability_;
    }
    ++datagrams_;
    if (dropped) ++dropped_;
    if (kind == Kind::kUserFrag) {
      ++frag_datagrams_;
      if (dropped) ++frag_dropped_;
    }
    return dropped;
  }

  TestLossCounts counts() const {
    return {datagrams_.load(), dropped_.load(), frag_datagrams_.load(), frag_dropped_.load(),
            data_submessages_.load()};
  }

 private:
  enum class Kind { kBuiltin, kUser, kUserFrag };

  // Walks the RTPS submessages (RTPS 2.x, section 9.4): a datagram is a user
  // one when any DATA, DATA_FRAG, HEARTBEAT(_FRAG), ACKNACK, NACK_FRAG or GAP
  // in it names a writer outside the built-in entities (entity kind with
  // both top bits set: discovery, liveliness). Adds its user DATA and
  // DATA_FRAG submessages to `*data`.
  static Kind classify(const uint8_t* buffer, uint32_t length, uint64_t* data) {
    constexpr uint32_t kHeader = 20;  // "RTPS", version, vendor, GUID prefix
    if (length < kHeader || buffer[0] != 'R' || buffer[1] != 'T' || buffer[2] != 'P' ||
        buffer[3] != 'S')
      return Kind::kBuiltin;
    Kind kind = Kind::kBuiltin;
    uint32_t pos = kHeader;
    while (pos + 4 <= length) {
      const uint8_t id = buffer[pos];
      const bool little = (buffer[pos + 1] & 0x01) != 0;
      const uint32_t declared = little ? (buffer[pos + 2] | (buffer[pos + 3] << 8))
                                       : ((buffer[pos + 2] << 8) | buffer[pos + 3]);
      const uint32_t body = pos + 4;
      // Length 0 means "to the end of the message", except for INFO_TS and PAD.
      const uint32_t size = (declared == 0 && id != 0x09 && id != 0x01) ? length - body : declared;
      uint32_t writer_at = 0;
      switch (id) {
        case 0x15:  // DATA: extraFlags, octetsToInlineQos, readerId, writerId
        case 0x16:  // DATA_FRAG
          writer_at = body + 8;
          break;
        case 0x06:  // ACKNACK: readerId, writerId
        case 0x07:  // HEARTBEAT
        case 0x08:  // GAP
        case 0x12:  // NACK_FRAG
        case 0x13:  // HEARTBEAT_FRAG
          writer_at = body + 4;
          break;
        default:
          break;
      }
      if (writer_at != 0 && writer_at + 4 <= length && (buffer[writer_at + 3] & 0xC0) != 0xC0) {
        if (id == 0x15 || id == 0x16) ++*data;
        if (id == 0x16) return Kind::kUserFrag;
        kind = Kind::kUser;
      }
      if (size > length - body) break;
      pos = body + size;
    }
    return kind;
  }

  const double probability_;
  std::mutex mutex_;
  // A fixed seed: the same loss pattern for the same sequence of sends.
  std::mt19937_64 engine_{0x5eed10551u};                      // guarded by mutex_
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};  // guarded by mutex_
  std::atomic<uint64_t> datagrams_{0};
  std::atomic<uint64_t> dropped_{0};
  std::atomic<uint64_t> frag_datagrams_{0};
  std::atomic<uint64_t> frag_dropped_{0};
  std::atomic<uint64_t> data_submessages_{0};
};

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

// The profile's QoS with its transports replaced by the lossy test transport.
Result<fdds::DomainParticipantQos> lossy_qos(const std::string& profile,
                                             std::shared_ptr<detail::TestLoss> loss) {
  using R = Result<fdds::DomainParticipantQos>;
  namespace rtps = eprosima::fastdds::rtps;
  fdds::DomainParticipantQos qos;
  if (fdds::DomainParticipantFactory::get_instance()->get_participant_qos_from_profile(
          profile, qos) != ReturnCode_t::RETCODE_OK)
    return R::failure("no participant profile '" + profile + "'");
  auto lossy = std::make_shared<rtps::test_UDPv4TransportDescriptor>();
  // The same sockets as the profile's own UDP: buffers, interfaces and the
  // initial-peer ports stay, so the lossy run differs only in the losses.
  for (const auto& transport : qos.transport().user_transports) {
    auto udp = std::dynamic_pointer_cast<rtps::UDPv4TransportDescriptor>(transport);
    if (!udp) continue;
    lossy->sendBufferSize = udp->sendBufferSize;
    lossy->receiveBufferSize = udp->receiveBufferSize;
    lossy->interfaceWhiteList = udp->interfaceWhiteList;
    lossy->maxInitialPeersRange = udp->maxInitialPeersRange;
    lossy->TTL = udp->TTL;
    break;
  }
  lossy->messages_filter_ = [loss](eprosima::fastrtps::rtps::CDRMessage_t& message) {
    return loss->drop(message.buffer, message.length);
  };
  // Without the built-in transports there is no SHM, which would carry the
  // data between two processes of one host past the lossy socket.
  qos.transport().use_builtin_transports = false;
  qos.transport().user_transports = {lossy};
  return qos;
}

}  // namespace

void disable_intraprocess_delivery_for_tests() {
  namespace xml = eprosima::fastrtps::xmlparser;
  eprosima::fastrtps::LibrarySettingsAttributes settings =
      xml::XMLProfileManager::library_settings();
  settings.intraprocess_delivery = eprosima::fastrtps::INTRAPROCESS_OFF;
  xml::XMLProfileManager::library_settings(settings);
}

Status validate_test_loss_percent(double percent) {
  if (std::isfinite(percent) && percent >= 0.0 && percent <= 100.0) return Status::success();
  return Status::failure("DDS test loss must be a percentage in 0..100 (got " +
                         std::to_string(percent) + ")");
}

Participant::Participant(std::shared_ptr<detail::ParticipantImpl> impl, uint32_t domain_id)
    : impl_(std::move(impl)), domain_id_(domain_id) {}

Participant::~Participant() {
  if (!test_loss_) return;
  const TestLossCounts c = test_loss_->counts();
  // One line per process for the tests and benchmarks that set the loss.
  get_logger("dds")->info(
      "test loss: dropped {} of {} user datagrams sent ({} of {} with DATA_FRAG)", c.dropped,
      c.datagrams, c.frag_dropped, c.frag_datagrams);
}

std::optional<TestLossCounts> Participant::test_loss() const {
  if (!test_loss_) return std::nullopt;
  return test_loss_->counts();
}

Result<std::unique_ptr<Participant>> Participant::create(const std::string& xml_file,
                                                         const std::string& profile,
                                                         uint32_t domain_id,
                                                         const ParticipantOptions& options) {
  using R = Result<std::unique_ptr<Participant>>;
  if (options.test_loss_percent) {
    if (Status s = validate_test_loss_percent(*options.test_loss_percent); !s)
      return R::failure(s.error());
  }
  // A process killed earlier may have left its shared memory behind.
  clean_zombie_shm_once();
  if (Status s = load_profiles_once(xml_file); !s) return R::failure(s.error());
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  std::shared_ptr<detail::TestLoss> test_loss;
  fdds::DomainParticipant* participant = nullptr;
  if (options.test_loss_percent) {
    test_loss = std::make_shared<detail::TestLoss>(*options.test_loss_percent);
    auto qos = lossy_qos(profile, test_loss);
    if (!qos) return R::failure(qos.error() + " in " + xml_file);
    participant = factory->create_participant(static_cast<fdds::DomainId_t>(domain_id), *qos);
    get_logger("dds")->warn("TEST ONLY: {}% of user datagrams dropped (lossy UDP, no SHM)",
                            *options.test_loss_percent);
  } else {
    participant =
        factory->create_participant_with_profile(static_cast<fdds::DomainId_t>(domain_id), profile);
  }
  if (participant == nullptr) {
    return R::failure("cannot create DDS participant of profile '" + profile + "' from " +
                      xml_file + " on domain " + std::to_string(domain_id));
  }
  if (!detail::register_first_string_filter(participant)) {
    participant->delete_contained_entities();
    factory->delete_participant(participant);
    return R::failure("cannot register the first-string content filter");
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
  std::unique_ptr<Participant> result(new Participant(std::move(impl), domain_id));
  result->test_loss_ = std::move(test_loss);
  return R(std::move(result));
}

}  // namespace rgbd::dds
