#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "common/result.hpp"

namespace rgbd::dds {

namespace detail {
class ParticipantImpl;
class TestLoss;
}  // namespace detail

// FOR TESTS ONLY: lossy UDP in user space, because the kernels the tests run
// on have no netem qdisc. The participant's transports are replaced by Fast
// DDS's test_UDPv4Transport (the profile's UDP socket buffers, whitelist and
// initial-peer range are kept; SHM is off), whose filter drops each datagram
// carrying a user endpoint's submessages (DATA, DATA_FRAG, HEARTBEAT,
// ACKNACK, GAP, NACK_FRAG of frames, acks, status, poses...) with probability
// `test_loss_percent` / 100. Discovery and liveliness (built-in endpoints)
// pass untouched, so the tests measure data loss, not discovery time, and a
// lossy link does not look like a dead agent.
struct ParticipantOptions {
  std::optional<double> test_loss_percent;  // 0..100; unset: the profile as it is
};

// What the test loss did so far (all zero without it). Datagrams are counted
// per destination, as the transport sends them.
struct TestLossCounts {
  uint64_t datagrams = 0;       // user-endpoint datagrams the participant sent
  uint64_t dropped = 0;         // of those, dropped
  uint64_t frag_datagrams = 0;  // datagrams with a DATA_FRAG (large samples: frames, keyframes)
  uint64_t frag_dropped = 0;
  // DATA and DATA_FRAG submessages of user writers in the datagrams sent: a
  // sample sent to two readers counts twice, one a writer filtered out for
  // a reader (a GAP instead) not at all.
  uint64_t data_submessages = 0;
};

// FOR TESTS ONLY: Fast DDS delivers between endpoints of one process
// without a transport by default, and then a writer never applies its
// readers' content filters (the readers do). Turning that off for the whole
// process lets a single test watch what a writer sends to readers of
// another participant as it would to another process. Call before the
// first participant is created. Any thread.
void disable_intraprocess_delivery_for_tests();

// Fails, saying why, unless 0 <= `percent` <= 100. Any thread.
Status validate_test_loss_percent(double percent);

// One DDS domain participant, configured by a participant profile of an XML
// file (deploy/dds/*.xml). Publishers and subscribers made from it keep its
// internals alive, so destruction order among them does not matter; the
// last owner deletes the DDS entities in order (endpoints, topics, the
// participant).
class Participant {
 public:
  // Loads `xml_file` (once per process) and creates the participant of
  // `profile` on `domain_id` (overrides the profile's domain). Start-up
  // thread; any thread is safe.
  static Result<std::unique_ptr<Participant>> create(const std::string& xml_file,
                                                     const std::string& profile, uint32_t domain_id,
                                                     const ParticipantOptions& options = {});
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  // The domain this participant lives on. Any thread.
  uint32_t domain_id() const { return domain_id_; }
  // Counts of the test loss; nullopt when it is off. Any thread.
  std::optional<TestLossCounts> test_loss() const;
  // For Publisher/Subscriber only.
  const std::shared_ptr<detail::ParticipantImpl>& impl() const { return impl_; }

 private:
  Participant(std::shared_ptr<detail::ParticipantImpl> impl, uint32_t domain_id);
  std::shared_ptr<detail::ParticipantImpl> impl_;
  uint32_t domain_id_;
  std::shared_ptr<detail::TestLoss> test_loss_;
};

}  // namespace rgbd::dds
