// Replies reach only the client that asked: several PlannerClients on one
// domain with a real MapNode (one-host profile, private domain) each take
// from DDS exactly their own replies, none of the others' (counted where
// the reader takes, before the client looks at the id); with the filter off
// (the old path) each takes everyone's, which shows the count would catch a
// broken filter. And a client's requests in flight stay within its cap.
// In one process Fast DDS delivers intraprocess and the reader applies the
// filter itself (2.9 filters on the writer's side only for readers in other
// processes); map_query_benchmark, with map_server in its own process,
// measures what the writer-side filtering saves.

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "clients/planner/planner_client.hpp"
#include "map_server/dds/map_node.hpp"
#include "tests/unit/map_server/core/map_test_scene.hpp"

namespace rgbd {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

const std::string kXml = std::string(RGBD_SOURCE_DIR) + "/deploy/dds/one_host.xml";

uint32_t private_domain(uint32_t offset = 0) {
  return static_cast<uint32_t>((static_cast<size_t>(::getpid()) * 2654435761u + 71 + offset) %
                               200) +
         1;
}

// Polls `done` until it holds or `timeout` passed.
bool eventually(const std::function<bool()>& done, std::chrono::milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  while (!done()) {
    if (Clock::now() > deadline) return false;
    std::this_thread::sleep_for(5ms);
  }
  return true;
}

class PlannerReplies : public ::testing::Test {
 protected:
  void SetUp() override {
    map_ = std::make_unique<map::OccupancyMap>(map::test::test_config());
    map::MapNodeOptions options;
    options.dds_xml = kXml;
    options.domain = private_domain();
    options.max_queued_requests = max_queued_requests_;
    auto node = map::MapNode::create(options, *map_);
    ASSERT_TRUE(node.ok()) << node.error();
    node_ = std::move(node.value());
    if (run_at_once_) start_server();
  }
  void start_server() {
    server_ = std::thread([this] { node_->run(stop_); });
  }
  void TearDown() override {
    stop_ = true;
    if (server_.joinable()) server_.join();
  }

  std::unique_ptr<planner::PlannerClient> connect(const std::string& id, bool filter,
                                                  size_t max_in_flight = 32) {
    planner::ClientOptions o;
    o.dds_xml = kXml;
    o.domain = private_domain();
    o.client_id = id;
    o.timeout = 5s;
    o.filter_replies = filter;
    o.max_in_flight = max_in_flight;
    auto client = planner::PlannerClient::connect(o);
    EXPECT_TRUE(client.ok()) << client.error();
    if (!client) return nullptr;
    EXPECT_TRUE((*client)->wait_for_server(30s)) << id << ": no map server answered within 30 s";
    return std::move(client.value());
  }

  // Every client asks `queries` point queries at once, each from its own
  // thread; returns the counters before (after connecting) and after.
  struct Deltas {
    uint64_t requests = 0;
    uint64_t taken = 0;
    uint64_t foreign = 0;
  };
  std::vector<Deltas> ask_concurrently(
      const std::vector<std::unique_ptr<planner::PlannerClient>>& clients, int queries,
      uint64_t expected_taken_each) {
    // Answers to readiness probes that wait_for_server() gave up on may still
    // be on their way; they are not the queries'.
    std::this_thread::sleep_for(300ms);
    std::vector<planner::ClientCounters> before;
    for (const auto& c : clients) before.push_back(c->counters());
    std::vector<std::thread> threads;
    std::atomic<int> failures{0};
    for (const auto& c : clients) {
      threads.emplace_back([&, client = c.get()] {
        for (int q = 0; q < queries; ++q) {
          PointsQuery query;
          query.points = {{0.1 * q, 0.2, 0.3}};
          if (!client->query_points(query)) ++failures;
        }
      });
    }
    for (auto& t : threads) t.join();
    EXPECT_EQ(failures.load(), 0);
    // A reply is taken in the DDS listener thread just before its caller wakes;
    // the others' replies (unfiltered) may still be on their way.
    for (const auto& c : clients) {
      const uint64_t start = before[static_cast<size_t>(&c - clients.data())].replies_taken;
      EXPECT_TRUE(eventually(
          [&] { return c->counters().replies_taken - start >= expected_taken_each; }, 10s))
          << c->client_id() << ": waited 10 s for " << expected_taken_each << " replies taken";
    }
    // Anything more (a foreign reply the filter let through) would come now.
    std::this_thread::sleep_for(200ms);
    std::vector<Deltas> deltas;
    for (size_t i = 0; i < clients.size(); ++i) {
      const planner::ClientCounters after = clients[i]->counters();
      deltas.push_back({after.requests - before[i].requests,
                        after.replies_taken - before[i].replies_taken,
                        after.foreign_replies - before[i].foreign_replies});
    }
    return deltas;
  }

  size_t max_queued_requests_ = 1024;
  bool run_at_once_ = true;
  std::unique_ptr<map::OccupancyMap> map_;
  std::unique_ptr<map::MapNode> node_;
  std::atomic<bool> stop_{false};
  std::thread server_;
};

TEST_F(PlannerReplies, EachOfThreeClientsTakesExactlyItsOwnReplies) {
  constexpr int kQueries = 60;
  std::vector<std::unique_ptr<planner::PlannerClient>> clients;
  for (const char* id : {"replies-a", "replies-b", "replies-c"}) {
    clients.push_back(connect(id, true));
    ASSERT_NE(clients.back(), nullptr);
  }
  const auto deltas = ask_concurrently(clients, kQueries, kQueries);
  for (size_t i = 0; i < clients.size(); ++i) {
    SCOPED_TRACE(clients[i]->client_id());
    EXPECT_EQ(deltas[i].requests, static_cast<uint64_t>(kQueries));
    EXPECT_EQ(deltas[i].taken, static_cast<uint64_t>(kQueries));
    EXPECT_EQ(deltas[i].foreign, 0u);
    EXPECT_EQ(clients[i]->counters().stray_replies, 0u);
  }
}

TEST_F(PlannerReplies, WithoutTheFilterEveryClientTakesEveryonesReplies) {
  constexpr int kQueries = 40;
  std::vector<std::unique_ptr<planner::PlannerClient>> clients;
  for (const char* id : {"unfiltered-a", "unfiltered-b", "unfiltered-c"}) {
    clients.push_back(connect(id, false));
    ASSERT_NE(clients.back(), nullptr);
  }
  const auto deltas = ask_concurrently(clients, kQueries, 3 * kQueries);
  // At least everyone's: a late probe answer of another client may come too.
  for (size_t i = 0; i < clients.size(); ++i) {
    SCOPED_TRACE(clients[i]->client_id());
    EXPECT_GE(deltas[i].taken, static_cast<uint64_t>(3 * kQueries));
    EXPECT_GE(deltas[i].foreign, static_cast<uint64_t>(2 * kQueries));
  }
}

TEST_F(PlannerReplies, AFilteredClientAmongUnfilteredOnesTakesOnlyItsOwn) {
  constexpr int kQueries = 40;
  std::vector<std::unique_ptr<planner::PlannerClient>> clients;
  clients.push_back(connect("mixed-filtered", true));
  clients.push_back(connect("mixed-unfiltered", false));
  ASSERT_NE(clients[0], nullptr);
  ASSERT_NE(clients[1], nullptr);
  const auto deltas = ask_concurrently(clients, kQueries, kQueries);
  EXPECT_EQ(deltas[0].taken, static_cast<uint64_t>(kQueries));
  EXPECT_EQ(deltas[0].foreign, 0u);
  EXPECT_GE(deltas[1].taken, static_cast<uint64_t>(2 * kQueries));
  EXPECT_GE(deltas[1].foreign, static_cast<uint64_t>(kQueries));
}

TEST_F(PlannerReplies, RequestsInFlightStayWithinTheCap) {
  constexpr int kThreads = 8;
  constexpr int kQueries = 25;
  auto client = connect("capped", true, 2);
  ASSERT_NE(client, nullptr);
  std::vector<std::thread> threads;
  std::atomic<int> failures{0};
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&] {
      for (int q = 0; q < kQueries; ++q) {
        PointsQuery query;
        query.points = {{0.0, 0.0, 0.5}};
        if (!client->query_points(query)) ++failures;
      }
    });
  }
  for (auto& t : threads) t.join();
  const planner::ClientCounters c = client->counters();
  EXPECT_EQ(failures.load(), 0);
  EXPECT_EQ(c.replies, static_cast<uint64_t>(kThreads * kQueries));
  EXPECT_LE(c.max_in_flight_seen, 2u);
  EXPECT_EQ(c.in_flight, 0u);
  // Eight threads on two slots: most of them waited, none gave up.
  EXPECT_GT(c.in_flight_waits, 0u);
  EXPECT_EQ(c.in_flight_rejected, 0u);
}

// No server on this domain: two requests hold both slots until their own
// timeout, and a third, with a shorter one, fails without being sent.
TEST(PlannerInFlight, ARequestBeyondTheCapFailsClearlyWhenNoSlotFrees) {
  planner::ClientOptions o;
  o.dds_xml = kXml;
  o.domain = private_domain(100);
  o.client_id = "capped-no-server";
  o.timeout = 3s;
  o.max_in_flight = 2;
  auto connected = planner::PlannerClient::connect(o);
  ASSERT_TRUE(connected.ok()) << connected.error();
  planner::PlannerClient& client = **connected;
  std::vector<std::thread> holders;
  for (int i = 0; i < 2; ++i) holders.emplace_back([&] { (void)client.summary(); });
  ASSERT_TRUE(eventually([&] { return client.counters().in_flight == 2; }, 2s))
      << "waited 2 s for two requests in flight";
  client.set_timeout(200ms);
  const auto t0 = Clock::now();
  auto refused = client.summary();
  const auto waited = Clock::now() - t0;
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().find("too many map requests in flight: 2"), std::string::npos)
      << refused.error();
  EXPECT_GE(waited, 190ms);
  EXPECT_LT(waited, 2500ms) << "gave up before the holders' 3 s timeout";
  for (auto& t : holders) t.join();
  const planner::ClientCounters c = client.counters();
  EXPECT_EQ(c.requests, 2u);  // the refused one was never sent
  EXPECT_EQ(c.timeouts, 2u);
  EXPECT_EQ(c.in_flight_waits, 1u);
  EXPECT_EQ(c.in_flight_rejected, 1u);
  EXPECT_EQ(c.max_in_flight_seen, 2u);
  EXPECT_EQ(c.in_flight, 0u);
}

TEST(PlannerInFlight, ConnectRefusesAZeroCapAndAnIdTheFilterCannotQuote) {
  planner::ClientOptions o;
  o.dds_xml = kXml;
  o.domain = private_domain(100);
  o.max_in_flight = 0;
  auto zero = planner::PlannerClient::connect(o);
  ASSERT_FALSE(zero.ok());
  EXPECT_NE(zero.error().find("max_in_flight"), std::string::npos) << zero.error();
  o.max_in_flight = 4;
  o.client_id = "o'brien";
  auto quoted = planner::PlannerClient::connect(o);
  ASSERT_FALSE(quoted.ok());
  EXPECT_NE(quoted.error().find("client_id"), std::string::npos) << quoted.error();
}

// Until run() starts the request thread, nothing drains its queue (here of
// one request): a costly request beyond it is refused at once as busy,
// counted, while point queries, answered in the DDS thread, go on; once
// the node runs, the queued one is answered.
class PlannerBusyServer : public PlannerReplies {
 protected:
  PlannerBusyServer() {
    max_queued_requests_ = 1;
    run_at_once_ = false;
  }
};

TEST_F(PlannerBusyServer, CostlyRequestsBeyondTheQueueAreRefusedAsBusyWhilePointsAreAnswered) {
  auto waiting = connect("waiting", true);
  auto refused = connect("refused", true);
  ASSERT_TRUE(waiting && refused);
  ElevationQuery grid;
  grid.min_xy = {-1.0, -1.0};
  grid.max_xy = {1.0, 1.0};
  waiting->set_timeout(60s);
  std::thread first([&] {
    auto answer = waiting->elevation_grid(grid);
    EXPECT_TRUE(answer.ok()) << answer.error();
  });
  ASSERT_TRUE(eventually([&] { return node_->counters().requests_waiting == 1; }, 30s))
      << "waited 30 s for the first grid request to reach the request thread's queue";

  auto busy = refused->elevation_grid(grid);
  ASSERT_FALSE(busy.ok());
  EXPECT_NE(busy.error().find("map server busy"), std::string::npos) << busy.error();
  PointsQuery points;
  points.points = {{0.0, 0.0, 0.5}};
  auto answered = refused->query_points(points);
  EXPECT_TRUE(answered.ok()) << answered.error();

  const map::MapNodeCounters before_run = node_->counters();
  EXPECT_EQ(before_run.requests_waiting, 1u);
  EXPECT_EQ(before_run.requests_queued, 0u);
  EXPECT_GE(before_run.requests_quick, 2u);  // the busy refusal and the points
  EXPECT_EQ(node_->status().rejected["request_busy"], 1u);

  start_server();
  first.join();
  const map::MapNodeCounters after_run = node_->counters();
  EXPECT_EQ(after_run.requests_waiting, 0u);
  EXPECT_EQ(after_run.requests_queued, 1u);
  EXPECT_EQ(refused->counters().errors, 1u);
  EXPECT_EQ(waiting->counters().timeouts, 0u);
}

}  // namespace
}  // namespace rgbd
