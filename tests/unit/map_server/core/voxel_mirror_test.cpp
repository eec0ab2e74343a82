// VoxelMirror, the receiver of map/updates: in order, late join from a
// history, gaps and their recovery, refusals, and validation of records.

#include "common/map_update.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <iterator>
#include <limits>
#include <random>
#include <set>
#include <vector>

#include "common/voxel_key.hpp"

namespace rgbd {
namespace {

uint64_t key(uint16_t x, uint16_t y = 32768, uint16_t z = 32768, uint8_t depth = 16) {
  return pack_voxel_key({x, y, z, depth});
}

std::vector<uint64_t> minus(const std::vector<uint64_t>& a, const std::vector<uint64_t>& b) {
  std::vector<uint64_t> out;
  std::set_difference(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(out));
  return out;
}

// The publishing side as map_server does it, on given sets: a snapshot on
// publications 1, 1 + n, ..., otherwise the delta from the last one.
class FakeServer {
 public:
  explicit FakeServer(int snapshot_every) : every_(snapshot_every) {}

  MapUpdateRecord publish(const std::vector<uint64_t>& now) {
    MapUpdateRecord r;
    r.sequence = ++sequence_;
    r.kind = (r.sequence - 1) % every_ == 0 ? MapUpdateKind::kSnapshot : MapUpdateKind::kDelta;
    r.from_map_version = version_;
    version_ += 1 + r.sequence % 3;  // versions need not be consecutive
    r.map_version = version_;
    r.graph_version = r.sequence / 4;
    r.resolution = 0.05;
    r.occupied_total = now.size();
    if (r.kind == MapUpdateKind::kSnapshot) {
      r.added = now;
    } else {
      r.added = minus(now, last_);
      r.removed = minus(last_, now);
    }
    last_ = now;
    return r;
  }

 private:
  int every_;
  uint64_t sequence_ = 0;
  uint64_t version_ = 0;
  std::vector<uint64_t> last_;
};

// A map that grows and changes: each step removes some leaves and adds more.
std::vector<std::vector<uint64_t>> evolving_sets(size_t steps, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<uint16_t> k(32700, 32900);
  std::set<uint64_t> s;
  std::vector<std::vector<uint64_t>> out;
  for (size_t i = 0; i < steps; ++i) {
    std::vector<uint64_t> present(s.begin(), s.end());
    std::shuffle(present.begin(), present.end(), rng);
    for (size_t j = 0; j < present.size() / 10; ++j) s.erase(present[j]);
    for (int j = 0; j < 40; ++j) s.insert(key(k(rng), k(rng), k(rng)));
    out.emplace_back(s.begin(), s.end());
  }
  return out;
}

TEST(VoxelMirror, FollowsInOrderUpdates) {
  VoxelMirror m;
  EXPECT_FALSE(m.in_sync());
  EXPECT_EQ(m.version(), 0u);
  FakeServer server(16);
  const auto sets = evolving_sets(40, 1);
  for (size_t i = 0; i < sets.size(); ++i) {
    const MapUpdateRecord r = server.publish(sets[i]);
    const VoxelChange c = m.apply(r);
    ASSERT_EQ(c.outcome, VoxelChange::kApplied) << i << ": " << c.reason;
    EXPECT_TRUE(c.reason.empty());
    EXPECT_EQ(c.reset, i == 0) << i;  // later snapshots arrive in sync: diffs
    if (r.kind == MapUpdateKind::kDelta) {
      EXPECT_EQ(c.added, r.added);
      EXPECT_EQ(c.removed, r.removed);
    }
    EXPECT_TRUE(m.in_sync());
    EXPECT_EQ(m.voxels(), sets[i]);
    EXPECT_EQ(m.version(), r.map_version);
    EXPECT_EQ(m.graph_version(), r.graph_version);
    EXPECT_EQ(m.last_sequence(), r.sequence);
    EXPECT_EQ(m.resolution(), 0.05);
  }
  EXPECT_EQ(m.counters().snapshots, 3u);  // 1, 17, 33
  EXPECT_EQ(m.counters().deltas, 37u);
  EXPECT_EQ(m.counters().ignored + m.counters().gaps + m.counters().refused, 0u);
}

TEST(VoxelMirror, LateJoinerStartsAtTheSnapshotInItsHistory) {
  // Transient-local history of depth 2n, as map_server keeps it.
  const int n = 16;
  FakeServer server(n);
  const auto sets = evolving_sets(45, 2);
  std::deque<MapUpdateRecord> history;
  for (const auto& s : sets) {
    history.push_back(server.publish(s));
    if (history.size() > 2 * n) history.pop_front();
  }
  ASSERT_EQ(history.front().sequence, 14u);  // deltas 14, 15, 16 come before snapshot 17

  VoxelMirror m;
  std::vector<VoxelChange::Outcome> outcomes;
  bool first_applied_was_reset = false;
  for (const MapUpdateRecord& r : history) {
    const VoxelChange c = m.apply(r);
    if (c.outcome == VoxelChange::kApplied && m.counters().snapshots + m.counters().deltas == 1)
      first_applied_was_reset = c.reset && r.kind == MapUpdateKind::kSnapshot;
    outcomes.push_back(c.outcome);
  }
  EXPECT_TRUE(first_applied_was_reset);
  EXPECT_EQ(outcomes[0], VoxelChange::kIgnored);
  EXPECT_EQ(outcomes[2], VoxelChange::kIgnored);
  EXPECT_EQ(outcomes[3], VoxelChange::kApplied);
  EXPECT_EQ(m.counters().ignored, 3u);
  EXPECT_EQ(m.counters().snapshots, 2u);  // 17 (reset) and 33 (in sync)
  EXPECT_EQ(m.counters().gaps, 0u);
  EXPECT_TRUE(m.in_sync());
  EXPECT_EQ(m.voxels(), sets.back());

  // Live samples after the history go on as deltas.
  const auto more = evolving_sets(50, 2);
  const VoxelChange c = m.apply(server.publish(more.back()));
  EXPECT_EQ(c.outcome, VoxelChange::kApplied);
  EXPECT_EQ(m.voxels(), more.back());
}

TEST(VoxelMirror, StaleDeltasAfterASnapshotAreIgnored) {
  FakeServer server(4);
  const auto sets = evolving_sets(6, 3);
  std::vector<MapUpdateRecord> rs;
  for (const auto& s : sets) rs.push_back(server.publish(s));
  // Publications 1..6: snapshot at 1 and 5. Receive snapshot 5 first, then a
  // replay of the delta 4 (older) and the delta 6.
  VoxelMirror m;
  ASSERT_EQ(rs[4].kind, MapUpdateKind::kSnapshot);
  EXPECT_EQ(m.apply(rs[4]).outcome, VoxelChange::kApplied);
  const VoxelChange stale = m.apply(rs[3]);
  EXPECT_EQ(stale.outcome, VoxelChange::kIgnored);
  EXPECT_NE(stale.reason.find("stale"), std::string::npos) << stale.reason;
  EXPECT_TRUE(m.in_sync());
  EXPECT_EQ(m.voxels(), sets[4]);
  EXPECT_EQ(m.apply(rs[5]).outcome, VoxelChange::kApplied);
  EXPECT_EQ(m.voxels(), sets[5]);
}

TEST(VoxelMirror, GapDropsOutOfSyncUntilTheNextSnapshot) {
  FakeServer server(8);
  const auto sets = evolving_sets(20, 4);
  std::vector<MapUpdateRecord> rs;
  for (const auto& s : sets) rs.push_back(server.publish(s));
  VoxelMirror m;
  for (size_t i = 0; i < 3; ++i) ASSERT_EQ(m.apply(rs[i]).outcome, VoxelChange::kApplied);
  // Publication 4 (index 3) is lost.
  const VoxelChange gap = m.apply(rs[4]);
  EXPECT_EQ(gap.outcome, VoxelChange::kGap);
  EXPECT_TRUE(gap.added.empty());
  EXPECT_FALSE(gap.reason.empty());
  EXPECT_FALSE(m.in_sync());
  EXPECT_EQ(m.voxels(), sets[2]);  // untouched: what it last knew
  for (size_t i = 5; i < 8; ++i) EXPECT_EQ(m.apply(rs[i]).outcome, VoxelChange::kIgnored);
  // Publication 9 (index 8) is a snapshot: a reset, since the viewer's copy
  // may be anything.
  ASSERT_EQ(rs[8].kind, MapUpdateKind::kSnapshot);
  const VoxelChange back = m.apply(rs[8]);
  EXPECT_EQ(back.outcome, VoxelChange::kApplied);
  EXPECT_TRUE(back.reset);
  EXPECT_EQ(back.added, sets[8]);
  EXPECT_TRUE(m.in_sync());
  for (size_t i = 9; i < rs.size(); ++i) EXPECT_EQ(m.apply(rs[i]).outcome, VoxelChange::kApplied);
  EXPECT_EQ(m.voxels(), sets.back());
  EXPECT_EQ(m.counters().gaps, 1u);
  EXPECT_EQ(m.counters().ignored, 3u);
}

MapUpdateRecord snapshot(std::vector<uint64_t> keys, uint64_t version) {
  MapUpdateRecord r;
  r.sequence = 1;
  r.kind = MapUpdateKind::kSnapshot;
  r.map_version = version;
  r.resolution = 0.05;
  r.occupied_total = keys.size();
  r.added = std::move(keys);
  return r;
}

MapUpdateRecord delta(uint64_t from, uint64_t to, std::vector<uint64_t> added,
                      std::vector<uint64_t> removed, uint64_t total) {
  MapUpdateRecord r;
  r.sequence = 2;
  r.kind = MapUpdateKind::kDelta;
  r.from_map_version = from;
  r.map_version = to;
  r.resolution = 0.05;
  r.added = std::move(added);
  r.removed = std::move(removed);
  r.occupied_total = total;
  return r;
}

TEST(VoxelMirror, DeltasBeforeAnySnapshotAreIgnored) {
  VoxelMirror m;
  const VoxelChange c = m.apply(delta(0, 3, {key(1)}, {}, 1));
  EXPECT_EQ(c.outcome, VoxelChange::kIgnored);
  EXPECT_EQ(m.counters().ignored, 1u);
  EXPECT_TRUE(m.voxels().empty());
  EXPECT_FALSE(m.in_sync());
}

TEST(VoxelMirror, InconsistentDeltasAreRefusedAndLeaveTheSetAlone) {
  const std::vector<uint64_t> base = {key(10), key(20), key(30)};
  struct Case {
    const char* what;
    MapUpdateRecord r;
  };
  const Case cases[] = {
      {"removes an absent key", delta(5, 6, {}, {key(11)}, 2)},
      {"adds a present key", delta(5, 6, {key(20)}, {}, 4)},
      {"wrong total", delta(5, 6, {key(40)}, {key(10)}, 4)},
      {"other resolution",
       [] {
         MapUpdateRecord r = delta(5, 6, {key(40)}, {}, 4);
         r.resolution = 0.1;
         return r;
       }()},
      {"invalid record", delta(5, 6, {key(40), key(35)}, {}, 5)},  // unsorted
  };
  for (const Case& tc : cases) {
    VoxelMirror m;
    ASSERT_EQ(m.apply(snapshot(base, 5)).outcome, VoxelChange::kApplied);
    const VoxelChange c = m.apply(tc.r);
    EXPECT_EQ(c.outcome, VoxelChange::kRefused) << tc.what;
    EXPECT_FALSE(c.reason.empty()) << tc.what;
    EXPECT_FALSE(m.in_sync()) << tc.what;
    EXPECT_EQ(m.voxels(), base) << tc.what;
    EXPECT_EQ(m.version(), 5u) << tc.what;
    EXPECT_EQ(m.counters().refused, 1u) << tc.what;
    // Nothing applies until a snapshot; the snapshot then resets.
    EXPECT_EQ(m.apply(delta(5, 6, {key(40)}, {}, 4)).outcome, VoxelChange::kIgnored) << tc.what;
    const VoxelChange back = m.apply(snapshot({key(50)}, 9));
    EXPECT_TRUE(back.reset) << tc.what;
    EXPECT_EQ(m.voxels(), std::vector<uint64_t>{key(50)});
    EXPECT_TRUE(m.in_sync());
  }
  // A consistent delta on the same base goes through.
  VoxelMirror m;
  m.apply(snapshot(base, 5));
  const VoxelChange ok = m.apply(delta(5, 6, {key(15), key(40)}, {key(10)}, 4));
  ASSERT_EQ(ok.outcome, VoxelChange::kApplied) << ok.reason;
  EXPECT_EQ(m.voxels(), (std::vector<uint64_t>{key(15), key(20), key(30), key(40)}));
}

TEST(VoxelMirror, SnapshotInSyncGivesTheDifferenceNotAReset) {
  VoxelMirror m;
  m.apply(snapshot({key(1), key(2), key(3)}, 4));
  const VoxelChange c = m.apply(snapshot({key(2), key(3), key(4), key(5)}, 7));
  EXPECT_EQ(c.outcome, VoxelChange::kApplied);
  EXPECT_FALSE(c.reset);
  EXPECT_EQ(c.added, (std::vector<uint64_t>{key(4), key(5)}));
  EXPECT_EQ(c.removed, std::vector<uint64_t>{key(1)});
  EXPECT_EQ(m.version(), 7u);
  EXPECT_EQ(m.voxels().size(), 4u);
  // The same set again: nothing to tell a viewer.
  const VoxelChange same = m.apply(snapshot({key(2), key(3), key(4), key(5)}, 8));
  EXPECT_FALSE(same.reset);
  EXPECT_TRUE(same.added.empty());
  EXPECT_TRUE(same.removed.empty());
  // A snapshot at another resolution (a restarted server) resets: its keys
  // mean other cubes.
  MapUpdateRecord coarse = snapshot({key(2)}, 1);
  coarse.resolution = 0.1;
  const VoxelChange reset = m.apply(coarse);
  EXPECT_TRUE(reset.reset);
  EXPECT_EQ(m.resolution(), 0.1);
  EXPECT_EQ(m.version(), 1u);
}

TEST(MapUpdateValidation, RefusesMalformedRecords) {
  EXPECT_TRUE(validate(snapshot({key(1), key(2)}, 1)).ok());
  EXPECT_TRUE(validate(snapshot({}, 0)).ok());  // an empty map at start-up
  EXPECT_TRUE(validate(delta(1, 2, {key(3)}, {key(1)}, 2)).ok());
  EXPECT_TRUE(validate(delta(1, 2, {}, {}, 2)).ok());
  EXPECT_TRUE(validate(snapshot({key(2, 32768, 32768, 15), key(4, 32768, 32768, 15)}, 1)).ok());

  auto refused = [](MapUpdateRecord r, const char* why) {
    const Status s = validate(r);
    EXPECT_FALSE(s.ok()) << why;
    EXPECT_FALSE(s.error().empty()) << why;
  };
  MapUpdateRecord r = snapshot({key(1)}, 1);
  r.resolution = 0.0;
  refused(r, "zero resolution");
  r.resolution = -0.05;
  refused(r, "negative resolution");
  r.resolution = std::numeric_limits<double>::quiet_NaN();
  refused(r, "NaN resolution");
  r.resolution = std::numeric_limits<double>::infinity();
  refused(r, "infinite resolution");
  refused(snapshot({key(2), key(1)}, 1), "unsorted");
  refused(snapshot({key(1), key(1)}, 1), "duplicate");
  refused(snapshot({key(3, 32768, 32768, 15)}, 1), "low bits set below the depth");
  refused(snapshot({key(2, 32768, 32768, 0)}, 1), "depth 0");
  refused(snapshot({key(1) | (uint64_t{17} << 48)}, 1), "depth 17");
  refused(snapshot({uint64_t{1} << 60}, 1), "bits above 53");
  MapUpdateRecord with_removed = snapshot({key(1)}, 1);
  with_removed.removed = {key(2)};
  refused(with_removed, "snapshot with removed");
  MapUpdateRecord total = snapshot({key(1)}, 1);
  total.occupied_total = 2;
  refused(total, "snapshot total");
  refused(delta(3, 3, {}, {}, 0), "delta not forward");
  refused(delta(4, 3, {}, {}, 0), "delta backward");
  refused(delta(1, 2, {key(1)}, {key(1)}, 1), "added and removed");
  refused(delta(1, 2, {}, {key(5), key(4)}, 0), "removed unsorted");
}

}  // namespace
}  // namespace rgbd
