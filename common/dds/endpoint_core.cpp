#include "common/dds/endpoint_core.hpp"

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <utility>

#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/ContentFilteredTopic.hpp>

#include "common/dds/first_string_filter.hpp"
#include "common/dds/participant.hpp"
#include "common/dds/participant_impl.hpp"
#include "common/logging.hpp"

namespace rgbd::dds::detail {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::Duration_t;
using eprosima::fastrtps::types::ReturnCode_t;

namespace {

Duration_t to_duration(std::chrono::milliseconds ms) {
  const auto count = ms.count() < 0 ? 0 : ms.count();
  return Duration_t(static_cast<int32_t>(count / 1000),
                    static_cast<uint32_t>((count % 1000) * 1000000));
}

// The QoS fields both endpoint kinds share, set in one place so a writer and
// its reader always agree.
template <typename Qos>
void apply_common(const TopicQos& qos, Qos& q) {
  const int32_t depth = qos.depth < 1 ? 1 : qos.depth;
  switch (qos.kind) {
    case QosKind::kLive:
      q.reliability().kind = fdds::BEST_EFFORT_RELIABILITY_QOS;
      q.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
      q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
      q.history().depth = depth;
      break;
    case QosKind::kReplay:
      q.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
      q.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
      q.history().kind = fdds::KEEP_ALL_HISTORY_QOS;
      // max_samples must be >= max_instances * max_samples_per_instance.
      q.resource_limits().max_instances = 1;
      q.resource_limits().max_samples_per_instance = depth;
      q.resource_limits().max_samples = depth;
      q.resource_limits().allocated_samples = depth;
      break;
    case QosKind::kService:
      q.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
      q.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
      q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
      q.history().depth = depth;
      q.resource_limits().max_instances = 1;
      q.resource_limits().max_samples_per_instance = depth;
      q.resource_limits().max_samples = depth;
      q.resource_limits().allocated_samples = depth < 16 ? depth : 16;
      break;
    case QosKind::kLatched:
    case QosKind::kStatus:
      q.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
      // A late joiner gets the history only if the reader is transient-local too.
      q.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
      q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
      q.history().depth = qos.kind == QosKind::kStatus ? 1 : depth;
      q.resource_limits().max_instances = 1;
      q.resource_limits().max_samples_per_instance = q.history().depth;
      q.resource_limits().max_samples = q.history().depth;
      q.resource_limits().allocated_samples = q.history().depth < 16 ? q.history().depth : 16;
      break;
  }
  q.reliability().max_blocking_time = to_duration(qos.max_blocking);
  // Data sharing (on by default for fixed-size types such as FrameAck) maps
  // a file per writer in /dev/shm that no lock guards: every kill -9 leaked
  // it for good. The SHM transport carries those samples as fast, and its
  // files are cleaned at start (shm_cleanup.hpp).
  q.data_sharing().off();
  if (qos.liveliness.count() > 0) {
    q.liveliness().kind = fdds::AUTOMATIC_LIVELINESS_QOS;
    q.liveliness().lease_duration = to_duration(qos.liveliness);
    // Four announcements per lease: one lost heartbeat is not a death.
    q.liveliness().announcement_period = to_duration(qos.liveliness / 4);
  }
}

// Matched-count bookkeeping for both listeners.
class MatchCounter {
 public:
  void set(int32_t current) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      count_ = current < 0 ? 0 : static_cast<size_t>(current);
    }
    changed_.notify_all();
  }
  bool wait_for(size_t count, std::chrono::milliseconds timeout) const {
    std::unique_lock<std::mutex> lock(mutex_);
    return changed_.wait_for(lock, timeout, [&] { return count_ >= count; });
  }
  size_t get() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return count_;
  }

 private:
  mutable std::mutex mutex_;
  mutable std::condition_variable changed_;
  size_t count_ = 0;  // guarded by mutex_
};

}  // namespace

// ---------------------------------------------------------------- writer

class WriterImpl : public fdds::DataWriterListener {
 public:
  WriterImpl(std::shared_ptr<ParticipantImpl> participant, fdds::Topic* topic)
      : participant_(std::move(participant)), topic_(topic) {}
  ~WriterImpl() override {
    if (writer_ != nullptr) {
      std::lock_guard<std::mutex> lock(participant_->mutex());
      participant_->publisher()->delete_datawriter(writer_);
    }
    participant_->release_topic(topic_);
  }

  void on_publication_matched(fdds::DataWriter*,
                              const fdds::PublicationMatchedStatus& info) override {
    matched_.set(info.current_count);
  }

  std::shared_ptr<ParticipantImpl> participant_;
  fdds::Topic* topic_;
  fdds::DataWriter* writer_ = nullptr;
  MatchCounter matched_;
};

WriterCore::WriterCore(std::unique_ptr<WriterImpl> impl) : impl_(std::move(impl)) {}
WriterCore::~WriterCore() = default;

Result<std::unique_ptr<WriterCore>> WriterCore::create(Participant& participant,
                                                       const std::string& topic_name,
                                                       fdds::TopicDataType* type,
                                                       const TopicQos& qos) {
  using R = Result<std::unique_ptr<WriterCore>>;
  auto topic = participant.impl()->acquire_topic(topic_name, type);
  if (!topic) return R::failure(topic.error());
  auto impl = std::make_unique<WriterImpl>(participant.impl(), *topic);

  fdds::DataWriterQos q = fdds::DATAWRITER_QOS_DEFAULT;
  apply_common(qos, q);
  if (qos.kind != QosKind::kLive) {
    // The 3 s default heartbeat makes a lost fragment of a 1.5 MB sample
    // cost seconds; 100 ms keeps repair quick at negligible traffic.
    q.reliable_writer_qos().times.heartbeatPeriod = Duration_t(0, 100000000);
  }
  {
    std::lock_guard<std::mutex> lock(participant.impl()->mutex());
    impl->writer_ = participant.impl()->publisher()->create_datawriter(
        *topic, q, impl.get(), fdds::StatusMask::publication_matched());
  }
  if (impl->writer_ == nullptr) {
    return R::failure("cannot create DataWriter on " + topic_name);
  }
  return R(std::unique_ptr<WriterCore>(new WriterCore(std::move(impl))));
}

Status WriterCore::write(const void* sample) {
  // Fast DDS only reads the sample; its API is not const-correct.
  const ReturnCode_t rc =
      impl_->writer_->write(const_cast<void*>(sample), fdds::HANDLE_NIL);  // NOLINT
  if (rc == ReturnCode_t::RETCODE_OK) return Status::success();
  if (rc == ReturnCode_t::RETCODE_TIMEOUT) {
    return Status::failure("write timed out on " + impl_->topic_->get_name() +
                           " (readers' histories full)");
  }
  return Status::failure("write failed on " + impl_->topic_->get_name() + " (code " +
                         std::to_string(rc()) + ")");
}

bool WriterCore::wait_for_matched(size_t count, std::chrono::milliseconds timeout) const {
  return impl_->matched_.wait_for(count, timeout);
}

size_t WriterCore::matched_count() const {
  return impl_->matched_.get();
}

Status WriterCore::wait_for_acknowledgments(std::chrono::milliseconds timeout) {
  if (impl_->writer_->wait_for_acknowledgments(to_duration(timeout)) == ReturnCode_t::RETCODE_OK) {
    return Status::success();
  }
  return Status::failure("not every reader acknowledged " + impl_->topic_->get_name());
}

// ---------------------------------------------------------------- reader

class ReaderImpl : public fdds::DataReaderListener {
 public:
  ReaderImpl(std::shared_ptr<ParticipantImpl> participant, fdds::Topic* topic, ReaderSink sink,
             bool live)
      : participant_(std::move(participant)), topic_(topic), sink_(std::move(sink)), live_(live) {}
  ~ReaderImpl() override {
    if (reader_ != nullptr) {
      reader_->set_listener(nullptr);
      {
        // Waits for a drain() in flight; later ones do nothing.
        std::lock_guard<std::mutex> drain_lock(drain_mutex_);
        stopped_ = true;
      }
      std::lock_guard<std::mutex> lock(participant_->mutex());
      participant_->subscriber()->delete_datareader(reader_);
    }
    if (filtered_ != nullptr) {
      // Before the related topic: Fast DDS refuses to delete a topic a
      // content-filtered topic still refers to.
      std::lock_guard<std::mutex> lock(participant_->mutex());
      participant_->participant()->delete_contentfilteredtopic(filtered_);
    }
    if (buffer_ != nullptr) type_.delete_data(buffer_);
    participant_->release_topic(topic_);
  }

  // DDS listener thread: take and hand on, nothing else.
  void on_data_available(fdds::DataReader* reader) override { drain(reader); }
  void on_subscription_matched(fdds::DataReader*,
                               const fdds::SubscriptionMatchedStatus& info) override {
    matched_.set(info.current_count);
  }
  void on_sample_lost(fdds::DataReader*, const fdds::SampleLostStatus& status) override {
    lost_.store(static_cast<uint64_t>(status.total_count));
  }
  void on_liveliness_changed(fdds::DataReader*,
                             const fdds::LivelinessChangedStatus& status) override {
    alive_.store(status.alive_count < 0 ? 0 : static_cast<size_t>(status.alive_count));
    if (status.not_alive_count_change > 0)
      liveliness_lost_.fetch_add(static_cast<uint64_t>(status.not_alive_count_change));
  }

  // Fast DDS holds the reader's own lock while it calls on_data_available,
  // and take_next_sample needs that lock: blocking on drain_mutex_ here
  // would deadlock with a consumer inside take_next_sample. So whoever
  // finds the mutex busy only raises pending_, and the holder loops again.
  void drain(fdds::DataReader* reader) {
    pending_.store(true);
    while (pending_.load()) {
      std::unique_lock<std::mutex> lock(drain_mutex_, std::try_to_lock);
      if (!lock.owns_lock()) return;  // the holder sees pending_
      pending_.store(false);
      if (stopped_) return;
      fdds::SampleInfo info;
      while (true) {
        if (reader->take_next_sample(buffer_, &info) != ReturnCode_t::RETCODE_OK) break;
        if (!info.valid_data) continue;  // disposal or unregistration notice
        ++received_;
        sink_.accept(buffer_);
      }
    }
  }

  std::shared_ptr<ParticipantImpl> participant_;
  fdds::Topic* topic_;
  ReaderSink sink_;
  const bool live_;
  fdds::TypeSupport type_;
  void* buffer_ = nullptr;  // guarded by drain_mutex_
  fdds::DataReader* reader_ = nullptr;
  fdds::ContentFilteredTopic* filtered_ = nullptr;
  bool stopped_ = false;  // guarded by drain_mutex_
  std::mutex drain_mutex_;
  std::atomic<bool> pending_{false};  // a drain() found drain_mutex_ busy
  std::atomic<uint64_t> received_{0};
  std::atomic<uint64_t> lost_{0};
  std::atomic<size_t> alive_{0};
  std::atomic<uint64_t> liveliness_lost_{0};
  MatchCounter matched_;
};

ReaderCore::ReaderCore(std::unique_ptr<ReaderImpl> impl) : impl_(std::move(impl)) {}
ReaderCore::~ReaderCore() = default;

Result<std::unique_ptr<ReaderCore>> ReaderCore::create(Participant& participant,
                                                       const std::string& topic_name,
                                                       fdds::TopicDataType* type,
                                                       const TopicQos& qos, ReaderSink sink,
                                                       const ContentFilter* filter) {
  using R = Result<std::unique_ptr<ReaderCore>>;
  // Names of content-filtered topics are unique per participant and never
  // on the wire (discovery carries the related topic's name).
  static std::atomic<uint64_t> filtered_topics{0};
  auto topic = participant.impl()->acquire_topic(topic_name, type);
  if (!topic) return R::failure(topic.error());
  auto impl = std::make_unique<ReaderImpl>(participant.impl(), *topic, std::move(sink),
                                           qos.kind == QosKind::kLive);
  impl->type_ = participant.impl()->type((*topic)->get_type_name());
  impl->buffer_ = impl->type_.create_data();

  fdds::DataReaderQos q = fdds::DATAREADER_QOS_DEFAULT;
  apply_common(qos, q);
  {
    std::lock_guard<std::mutex> lock(participant.impl()->mutex());
    fdds::TopicDescription* description = *topic;
    if (filter != nullptr) {
      const std::string name =
          topic_name + "/filtered/" + std::to_string(filtered_topics.fetch_add(1));
      impl->filtered_ = participant.impl()->participant()->create_contentfilteredtopic(
          name, *topic, filter->expression, filter->parameters, kFirstStringFilterClass);
      if (impl->filtered_ == nullptr) {
        return R::failure("cannot create the content filter '" + filter->expression + "' on " +
                          topic_name + " (needs one parameter, a quoted string)");
      }
      description = impl->filtered_;
    }
    impl->reader_ = participant.impl()->subscriber()->create_datareader(
        description, q, impl.get(),
        fdds::StatusMask::data_available()
            << fdds::StatusMask::subscription_matched() << fdds::StatusMask::sample_lost()
            << fdds::StatusMask::liveliness_changed());
  }
  if (impl->reader_ == nullptr) {
    return R::failure("cannot create DataReader on " + topic_name);
  }
  return R(std::unique_ptr<ReaderCore>(new ReaderCore(std::move(impl))));
}

bool ReaderCore::wait_for_matched(size_t count, std::chrono::milliseconds timeout) const {
  return impl_->matched_.wait_for(count, timeout);
}

size_t ReaderCore::matched_count() const {
  return impl_->matched_.get();
}
uint64_t ReaderCore::received() const {
  return impl_->received_.load();
}
uint64_t ReaderCore::lost() const {
  return impl_->lost_.load();
}
size_t ReaderCore::alive_writers() const {
  return impl_->alive_.load();
}
uint64_t ReaderCore::liveliness_lost() const {
  return impl_->liveliness_lost_.load();
}

}  // namespace rgbd::dds::detail
