#include "slam_server/core/tracks.hpp"

namespace rgbd::slam {

void remove_tracks(Tracks& tracks, const std::vector<bool>& drop) {
  size_t kept = 0;
  for (size_t i = 0; i < tracks.size(); ++i)
    if (!drop[i]) tracks[kept++] = tracks[i];
  tracks.resize(kept);
}

std::unordered_set<FeatureId> tracked_features(const Tracks& tracks) {
  std::unordered_set<FeatureId> tracked;
  for (const Track& t : tracks)
    if (t.feature != kNoFeature) tracked.insert(t.feature);
  return tracked;
}

int count_tracked(const Tracks& tracks, const std::vector<FeatureId>& features) {
  const std::unordered_set<FeatureId> tracked = tracked_features(tracks);
  int seen = 0;
  for (FeatureId f : features) seen += tracked.count(f) ? 1 : 0;
  return seen;
}

}  // namespace rgbd::slam
