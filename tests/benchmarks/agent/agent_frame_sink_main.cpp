// agent_frame_sink: the far end of the agent benchmark. Takes rgbd/frames
// (replay QoS) until the end of stream and reports what arrived; it decodes
// nothing, so the machine's two cores stay with the agent being measured.
#include <chrono>
#include <cstdio>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>

#include "common/dds/participant.hpp"
#include "common/dds/publisher.hpp"
#include "common/dds/subscriber.hpp"
#include "common/dds/topics.hpp"
#include "rgbd_msg/rgbd_framePubSubTypes.h"

int main(int argc, char** argv) {
  CLI::App app{"Receive the sensor agent's frames until its end of stream"};
  uint32_t domain = 0;
  std::string xml = std::string(RGBD_SOURCE_DIR) + "/deploy/dds/one_host.xml";
  std::string profile = rgbd::dds::kProfileOneHost;
  double timeout_s = 120.0;
  bool ack = false;
  app.add_option("--domain", domain, "DDS domain id")->required();
  app.add_option("--dds-xml", xml, "Fast DDS XML profiles")->capture_default_str();
  app.add_option("--dds-profile", profile, "participant profile")->capture_default_str();
  app.add_option("--timeout", timeout_s, "give up after this many seconds without a frame")
      ->capture_default_str();
  app.add_flag("--ack", ack, "acknowledge every frame on rgbd/frame_ack (for --pace reliable)");
  CLI11_PARSE(app, argc, argv);

  namespace dds = rgbd::dds;
  auto participant = dds::Participant::create(xml, profile, domain);
  if (!participant) {
    std::fprintf(stderr, "agent_frame_sink: %s\n", participant.error().c_str());
    return 1;
  }
  auto frames = dds::Subscriber<rgbd_msg::RgbdFramePubSubType>::create(
      **participant, dds::kTopicFrames, dds::TopicQos::replay(16));
  auto end = dds::Subscriber<rgbd_msg::EndOfStreamPubSubType>::create(
      **participant, dds::kTopicEndOfStream, dds::TopicQos::latched(1));
  auto acks = dds::Publisher<rgbd_msg::FrameAckPubSubType>::create(
      **participant, dds::kTopicFrameAck, dds::TopicQos::status());
  if (!frames || !end || !acks) {
    std::fprintf(stderr, "agent_frame_sink: cannot create the endpoints\n");
    return 1;
  }
  // Tells a waiting script that the reader exists (the agent waits for the match itself).
  std::printf("agent_frame_sink: ready on domain %u\n", domain);
  std::fflush(stdout);

  uint64_t received = 0;
  uint64_t gaps = 0;
  uint64_t bytes = 0;
  std::optional<uint64_t> last_seq;
  std::optional<rgbd_msg::EndOfStream> eos;
  auto last_frame = std::chrono::steady_clock::now();
  const auto timeout = std::chrono::duration<double>(timeout_s);
  for (;;) {
    if (auto f = (*frames)->take(std::chrono::milliseconds(50))) {
      if (last_seq && f->seq() != *last_seq + 1) ++gaps;
      last_seq = f->seq();
      ++received;
      bytes += f->color().size() + f->depth().size();
      last_frame = std::chrono::steady_clock::now();
      if (ack) {
        rgbd_msg::FrameAck a;
        a.seq(f->seq());
        a.frames_consumed(received);
        a.accepted(true);
        (void)(*acks)->publish(a);
      }
    }
    if (auto e = (*end)->take(std::chrono::milliseconds(0))) eos = *e;
    if (eos && received >= eos->frame_count()) break;
    if (std::chrono::steady_clock::now() - last_frame > timeout) break;
  }
  std::printf("agent_frame_sink: received %llu frames (%.1f MB), gaps %llu, end of stream %s\n",
              static_cast<unsigned long long>(received), static_cast<double>(bytes) / 1e6,
              static_cast<unsigned long long>(gaps),
              eos ? std::to_string(eos->frame_count()).c_str() : "missing");
  return eos && received == eos->frame_count() && gaps == 0 ? 0 : 1;
}
