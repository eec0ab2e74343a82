// The reply writer really filters: it sends each reply to the one client
// that asked, not to every client for the client to drop. A stand-in map
// service (the map server's request handler and the same map/request and
// map/reply endpoints as MapNode) runs on a participant whose lossy test
// transport, at 0 % loss, counts the DATA submessages it sends; intraprocess
// delivery is off for this process, so its three planners' readers are
// handled as readers of other processes are (Fast DDS 2.9 filters on the
// writer's side only for those).

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "clients/planner/planner_client.hpp"
#include "common/dds/participant.hpp"
#include "common/dds/publisher.hpp"
#include "common/dds/subscriber.hpp"
#include "common/dds/topics.hpp"
#include "map_server/dds/map_service.hpp"
#include "rgbd_msg/rgbd_mapPubSubTypes.h"
#include "tests/unit/map_server/core/map_test_scene.hpp"

namespace rgbd {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

const std::string kXml = std::string(RGBD_SOURCE_DIR) + "/deploy/dds/one_host.xml";
constexpr int kClients = 3;
constexpr int kQueries = 100;

uint32_t private_domain(uint32_t offset) {
  return static_cast<uint32_t>((static_cast<size_t>(::getpid()) * 2654435761u + 131 + offset) %
                               200) +
         1;
}

struct Exchange {
  uint64_t data_sent = 0;  // user DATA submessages the service sent while the planners asked
  std::vector<uint64_t> taken;
  std::vector<uint64_t> foreign;
};

// Three planners ask kQueries each at once; what the service sent meanwhile.
Exchange ask(bool filter, uint32_t domain) {
  Exchange run;
  dds::ParticipantOptions counted;
  counted.test_loss_percent = 0.0;
  auto participant = dds::Participant::create(kXml, dds::kProfileOneHost, domain, counted);
  EXPECT_TRUE(participant.ok()) << participant.error();
  if (!participant) return run;
  auto requests = dds::Subscriber<rgbd_msg::MapRequestPubSubType>::create(
      **participant, dds::kTopicMapRequest, dds::TopicQos::service());
  auto replies = dds::Publisher<rgbd_msg::MapReplyPubSubType>::create(
      **participant, dds::kTopicMapReply, dds::TopicQos::service());
  EXPECT_TRUE(requests.ok() && replies.ok());
  if (!requests || !replies) return run;
  map::OccupancyMap map(map::test::test_config());
  std::atomic<bool> stop{false};
  std::thread service([&] {
    while (!stop) {
      auto request = (*requests)->take(50ms);
      if (!request) continue;
      EXPECT_TRUE((*replies)->publish(map::answer_request(map, *request, {}, nullptr)).ok());
    }
  });

  std::vector<std::unique_ptr<planner::PlannerClient>> clients;
  for (int c = 0; c < kClients; ++c) {
    planner::ClientOptions o;
    o.dds_xml = kXml;
    o.domain = domain;
    o.client_id = "writer-filter-" + std::to_string(c);
    o.timeout = 5s;
    o.filter_replies = filter;
    auto client = planner::PlannerClient::connect(o);
    EXPECT_TRUE(client.ok()) << client.error();
    if (!client) break;
    EXPECT_TRUE((*client)->wait_for_server(30s)) << o.client_id << ": no answer within 30 s";
    clients.push_back(std::move(client.value()));
  }
  if (clients.size() == kClients) {
    // Late answers to the readiness probes may still be on their way.
    std::this_thread::sleep_for(300ms);
    std::vector<uint64_t> taken0, foreign0;
    for (const auto& c : clients) {
      taken0.push_back(c->counters().replies_taken);
      foreign0.push_back(c->counters().foreign_replies);
    }
    const uint64_t data0 = (*participant)->test_loss()->data_submessages;
    std::vector<std::thread> planners;
    for (const auto& c : clients) {
      planners.emplace_back([client = c.get()] {
        for (int q = 0; q < kQueries; ++q) EXPECT_TRUE(client->summary().ok());
      });
    }
    for (auto& t : planners) t.join();
    // The others' replies (unfiltered) may still be arriving.
    const uint64_t expected = filter ? kQueries : kClients * kQueries;
    const auto deadline = Clock::now() + 10s;
    for (size_t i = 0; i < clients.size(); ++i) {
      while (clients[i]->counters().replies_taken - taken0[i] < expected && Clock::now() < deadline)
        std::this_thread::sleep_for(5ms);
    }
    std::this_thread::sleep_for(200ms);
    run.data_sent = (*participant)->test_loss()->data_submessages - data0;
    std::printf("reply filter %s: %llu DATA submessages sent for %d replies to %d clients\n",
                filter ? "on" : "off", static_cast<unsigned long long>(run.data_sent),
                kClients * kQueries, kClients);
    for (size_t i = 0; i < clients.size(); ++i) {
      run.taken.push_back(clients[i]->counters().replies_taken - taken0[i]);
      run.foreign.push_back(clients[i]->counters().foreign_replies - foreign0[i]);
    }
  }
  clients.clear();
  stop = true;
  service.join();
  return run;
}

class PlannerWriterFilter : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { dds::disable_intraprocess_delivery_for_tests(); }
};

TEST_F(PlannerWriterFilter, TheServiceSendsEachReplyOnlyToTheClientThatAsked) {
  const Exchange run = ask(true, private_domain(0));
  ASSERT_EQ(run.taken.size(), static_cast<size_t>(kClients));
  for (int c = 0; c < kClients; ++c) {
    EXPECT_EQ(run.taken[static_cast<size_t>(c)], static_cast<uint64_t>(kQueries)) << "client " << c;
    EXPECT_EQ(run.foreign[static_cast<size_t>(c)], 0u) << "client " << c;
  }
  // One DATA per reply; a few resent ones at most.
  EXPECT_GE(run.data_sent, static_cast<uint64_t>(kClients * kQueries));
  EXPECT_LE(run.data_sent, static_cast<uint64_t>(kClients * kQueries * 11 / 10));
}

TEST_F(PlannerWriterFilter, WithoutTheFilterTheServiceSendsEveryReplyToEveryClient) {
  const Exchange run = ask(false, private_domain(1));
  ASSERT_EQ(run.taken.size(), static_cast<size_t>(kClients));
  for (int c = 0; c < kClients; ++c) {
    EXPECT_EQ(run.taken[static_cast<size_t>(c)], static_cast<uint64_t>(kClients * kQueries))
        << "client " << c;
  }
  EXPECT_GE(run.data_sent, static_cast<uint64_t>(kClients * kClients * kQueries));
}

}  // namespace
}  // namespace rgbd
