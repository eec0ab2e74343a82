#include "clients/planner/occupancy_mirror.hpp"

#include <condition_variable>
#include <mutex>
#include <utility>

#include "common/dds/direct_subscriber.hpp"
#include "common/dds/map_messages.hpp"
#include "common/dds/participant.hpp"
#include "common/dds/topics.hpp"
#include "rgbd_msg/rgbd_mapPubSubTypes.h"

namespace rgbd::planner {

struct OccupancyMirror::Impl {
  using UpdateSub = dds::DirectSubscriber<rgbd_msg::MapUpdatePubSubType>;

  std::unique_ptr<dds::Participant> participant;
  std::unique_ptr<UpdateSub> updates;

  mutable std::mutex mutex;
  mutable std::condition_variable changed;
  LocalOccupancy local;          // guarded by mutex
  mutable MirrorCounters count;  // guarded by mutex

  // DDS listener thread.
  void on_update(rgbd_msg::MapUpdate&& msg) {
    auto record = dds::from_msg(msg);
    std::lock_guard<std::mutex> lock(mutex);
    ++count.updates;
    if (!record) {
      ++count.updates_refused;
      return;
    }
    const VoxelChange change = local.apply(*record);
    if (change.outcome == VoxelChange::kGap || change.outcome == VoxelChange::kRefused)
      ++count.updates_refused;
    changed.notify_all();
  }
};

OccupancyMirror::OccupancyMirror() : impl_(std::make_unique<Impl>()) {}

OccupancyMirror::~OccupancyMirror() {
  impl_->updates.reset();  // no update arrives while the rest goes
}

Result<std::unique_ptr<OccupancyMirror>> OccupancyMirror::connect(const ClientOptions& options) {
  using R = Result<std::unique_ptr<OccupancyMirror>>;
  std::unique_ptr<OccupancyMirror> mirror(new OccupancyMirror());
  Impl& m = *mirror->impl_;
  auto participant = dds::Participant::create(options.dds_xml, options.dds_profile, options.domain);
  if (!participant) return R::failure(participant.error());
  m.participant = std::move(participant.value());
  auto updates = Impl::UpdateSub::create(
      *m.participant, dds::kTopicMapUpdates, dds::TopicQos::latched(dds::kMapUpdatesReaderHistory),
      [&m](rgbd_msg::MapUpdate&& msg) { m.on_update(std::move(msg)); });
  if (!updates) return R::failure("map/updates: " + updates.error());
  m.updates = std::move(updates.value());
  return R(std::move(mirror));
}

Result<OccupiedAnswer> OccupancyMirror::occupied(const std::vector<Eigen::Vector3d>& points) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->count.checks += points.size();
  return impl_->local.occupied(points);
}

bool OccupancyMirror::wait_for_version(uint64_t map_version,
                                       std::chrono::milliseconds timeout) const {
  std::unique_lock<std::mutex> lock(impl_->mutex);
  return impl_->changed.wait_for(lock, timeout, [&] {
    return impl_->local.in_sync() && impl_->local.version().map_version >= map_version;
  });
}

MapVersion OccupancyMirror::version() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->local.version();
}

bool OccupancyMirror::in_sync() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->local.in_sync();
}

size_t OccupancyMirror::occupied_leaves() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->local.occupied_leaves();
}

MirrorCounters OccupancyMirror::counters() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  MirrorCounters c = impl_->count;
  c.mirror = impl_->local.counters();
  return c;
}

}  // namespace rgbd::planner
