// The test-only lossy transport of Participant (ParticipantOptions::
// test_loss_percent): the range check, and that the loss hits the
// fragments of large samples while reliable delivery still repairs it.

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include <fastrtps/xmlparser/XMLProfileManager.h>

#include "common/dds/participant.hpp"
#include "common/dds/publisher.hpp"
#include "common/dds/subscriber.hpp"
#include "common/dds/topics.hpp"
#include "rgbd_msg/rgbd_framePubSubTypes.h"
#include "tests/unit/common/dds/dds_test_support.hpp"

namespace rgbd::dds {
namespace {

using namespace std::chrono_literals;
namespace t = testing;

const std::string kXml = std::string(RGBD_SOURCE_DIR) + "/deploy/dds/one_host.xml";

TEST(TestLoss, PercentagesOutsideZeroToHundredAreRejectedWithTheRange) {
  for (double ok : {0.0, 0.5, 10.0, 100.0}) EXPECT_TRUE(validate_test_loss_percent(ok).ok()) << ok;
  for (double bad :
       {-0.1, -10.0, 100.01, 250.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    const Status s = validate_test_loss_percent(bad);
    ASSERT_FALSE(s.ok()) << bad;
    EXPECT_NE(s.error().find("test loss"), std::string::npos) << s.error();
    EXPECT_NE(s.error().find("0..100"), std::string::npos) << s.error();
  }
}

TEST(TestLoss, ParticipantRefusesAnOutOfRangeLossBeforeTouchingDds) {
  ParticipantOptions options;
  options.test_loss_percent = 101.0;
  // A profile file that does not exist: the range is checked first.
  auto p = Participant::create("/nonexistent.xml", kProfileOneHost, 0, options);
  ASSERT_FALSE(p.ok());
  EXPECT_NE(p.error().find("0..100"), std::string::npos) << p.error();
  EXPECT_NE(p.error().find("101"), std::string::npos) << p.error();
}

using FramePub = Publisher<rgbd_msg::RgbdFramePubSubType>;
using FrameSub = Subscriber<rgbd_msg::RgbdFramePubSubType>;

TEST(TestLoss, DropsFrameFragmentsAndReliableDeliveryRepairsThem) {
  // Two participants of one process talk through intraprocess delivery,
  // past every transport; off, they go through the (lossy) UDP.
  eprosima::fastrtps::LibrarySettingsAttributes settings;
  settings.intraprocess_delivery = eprosima::fastrtps::INTRAPROCESS_OFF;
  eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings(settings);
  const uint32_t domain = t::private_domain("TestLoss.DropsFrameFragments");

  auto plain = Participant::create(kXml, kProfileOneHost, domain);
  ASSERT_TRUE(plain.ok()) << plain.error();
  EXPECT_FALSE((*plain)->test_loss().has_value());
  plain.value().reset();

  ParticipantOptions options;
  options.test_loss_percent = 30.0;
  auto a = Participant::create(kXml, kProfileOneHost, domain, options);
  auto b = Participant::create(kXml, kProfileOneHost, domain, options);
  ASSERT_TRUE(a.ok() && b.ok()) << a.error() << b.error();
  auto pub = FramePub::create(**a, kTopicFrames, TopicQos::replay(16));
  auto sub = FrameSub::create(**b, kTopicFrames, TopicQos::replay(16), 16);
  ASSERT_TRUE(pub.ok() && sub.ok());
  ASSERT_TRUE((*pub)->wait_for_matched(1, 20s));
  ASSERT_TRUE((*sub)->wait_for_matched(1, 20s));

  // 200 kB, about an fr1 frame: four fragments of ~64 kB.
  constexpr uint64_t kFrames = 10;
  for (uint64_t i = 0; i < kFrames; ++i) {
    const rgbd_msg::RgbdFrame frame = t::make_frame(i, 100 * 1024, 100 * 1024);
    ASSERT_TRUE((*pub)->publish(frame).ok());
    auto got = (*sub)->take(20s);
    ASSERT_TRUE(got) << "frame " << i << " never arrived";
    EXPECT_EQ(got->seq(), i);
    EXPECT_TRUE(*got == frame) << "frame " << i << " differs";
  }
  const TestLossCounts sent = *(*a)->test_loss();
  const TestLossCounts acked = *(*b)->test_loss();
  std::printf(
      "writer dropped %llu of %llu datagrams (%llu of %llu DATA_FRAG); reader %llu of %llu\n",
      static_cast<unsigned long long>(sent.dropped),
      static_cast<unsigned long long>(sent.datagrams),
      static_cast<unsigned long long>(sent.frag_dropped),
      static_cast<unsigned long long>(sent.frag_datagrams),
      static_cast<unsigned long long>(acked.dropped),
      static_cast<unsigned long long>(acked.datagrams));
  EXPECT_GE(sent.frag_datagrams, 4 * kFrames);
  EXPECT_GT(sent.frag_dropped, 0u);
  EXPECT_LT(sent.frag_dropped, sent.frag_datagrams);
  EXPECT_GT(acked.datagrams, 0u);  // the reader's acknacks go through the same filter
}

}  // namespace
}  // namespace rgbd::dds
