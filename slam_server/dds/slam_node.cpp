#include "slam_server/dds/slam_node.hpp"

#include <algorithm>
#include <chrono>
#include <map>
#include <optional>
#include <utility>

#include "common/dds/frame_messages.hpp"
#include "common/dds/participant.hpp"
#include "common/dds/publisher.hpp"
#include "common/dds/slam_messages.hpp"
#include "common/dds/subscriber.hpp"
#include "common/dds/topics.hpp"
#include "common/keyframe_preview.hpp"
#include "common/logging.hpp"
#include "common/timing.hpp"
#include "rgbd_msg/rgbd_framePubSubTypes.h"
#include "rgbd_msg/rgbd_slamPubSubTypes.h"
#include "rgbd_msg/rgbd_statusPubSubTypes.h"
#include "slam_server/dds/frame_intake.hpp"

namespace rgbd::slam {

namespace {

using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

std::chrono::milliseconds seconds_to_ms(double s) {
  return std::chrono::milliseconds(static_cast<int64_t>(s * 1000.0));
}

TrackingState to_state(TrackingStatus status) {
  switch (status) {
    case TrackingStatus::kInitialized:
      return TrackingState::kInitialized;
    case TrackingStatus::kTracking:
      return TrackingState::kTracking;
    case TrackingStatus::kVoOnly:
      return TrackingState::kVoOnly;
    case TrackingStatus::kMapOnly:
      return TrackingState::kMapOnly;
    case TrackingStatus::kLost:
      return TrackingState::kLost;
  }
  return TrackingState::kLost;
}

template <typename T>
std::unique_ptr<T> take_or_fail(Result<std::unique_ptr<T>> made, const char* what,
                                std::string* error) {
  if (!made) {
    if (error->empty()) *error = std::string(what) + ": " + made.error();
    return nullptr;
  }
  return std::move(made.value());
}

}  // namespace

struct SlamNode::Impl {
  using FrameSub = dds::Subscriber<rgbd_msg::RgbdFramePubSubType>;
  using EndSub = dds::Subscriber<rgbd_msg::EndOfStreamPubSubType>;
  using PosePub = dds::Publisher<rgbd_msg::TrackedPosePubSubType>;
  using KeyframePub = dds::Publisher<rgbd_msg::KeyframePubSubType>;
  using PreviewPub = dds::Publisher<rgbd_msg::KeyframePreviewPubSubType>;
  using GraphPub = dds::Publisher<rgbd_msg::OptimizedGraphPubSubType>;
  using AckPub = dds::Publisher<rgbd_msg::FrameAckPubSubType>;
  using StatusPub = dds::Publisher<rgbd_msg::ProcessStatusPubSubType>;

  SlamNodeOptions options;
  SlamConfig config;
  std::shared_ptr<spdlog::logger> log = get_logger("slam_server.node");

  std::unique_ptr<dds::Participant> participant;
  std::unique_ptr<FrameSub> frames;
  std::unique_ptr<EndSub> end_of_stream;
  std::unique_ptr<PosePub> poses;
  std::unique_ptr<KeyframePub> keyframes;
  std::unique_ptr<PreviewPub> previews;
  std::unique_ptr<GraphPub> graph;
  std::unique_ptr<AckPub> acks;
  std::unique_ptr<StatusPub> status;

  FrameIntake intake;
  std::unique_ptr<SlamPipeline> pipeline;
  StageTimings timings;
  SlamNodeCounters counters;
  std::optional<rgbd_msg::EndOfStream> eos;
  std::map<int64_t, int64_t> keyframe_stamps;  // keyframe id -> frame stamp
  uint64_t published_graph_version = 0;
  bool map_frame_settled = false;
  uint64_t map_frame_epoch = 0;  // added to graph versions once the map frame settled
  bool map_frame_refusal_logged = false;
  uint64_t frames_consumed = 0;

  uint64_t liveliness_lost_seen = 0;
  uint64_t agents_lost = 0;  // frame writers whose liveliness ended before their end of stream

  void handle(rgbd_msg::RgbdFrame&& msg);
  void publish_ack(uint64_t seq, bool accepted, uint64_t stream_id);
  void watch_agent_liveliness();
  void publish_graph_if_new(bool force);
  void publish_status();
  bool stream_complete() const;
  ProcessStatusRecord status_record() const;
};

SlamNode::SlamNode() : impl_(std::make_unique<Impl>()) {}
SlamNode::~SlamNode() = default;

Result<std::unique_ptr<SlamNode>> SlamNode::create(const SlamNodeOptions& options,
                                                   const SlamConfig& config) {
  using R = Result<std::unique_ptr<SlamNode>>;
  if (options.keyframe_history < 1) return R::failure("keyframe_history must be >= 1");
  if (options.preview_step < 1 || options.preview_step > 64)
    return R::failure("preview_step must be in 1..64");
  if (!(options.status_period_s > 0.0)) return R::failure("status_period_s must be > 0");
  std::unique_ptr<SlamNode> node(new SlamNode());
  Impl& n = *node->impl_;
  n.options = options;
  n.config = config;

  dds::ParticipantOptions participant_options;
  participant_options.test_loss_percent = options.dds_test_loss_percent;
  auto participant = dds::Participant::create(options.dds_xml, options.dds_profile, options.domain,
                                              participant_options);
  if (!participant) return R::failure(participant.error());
  n.participant = std::move(participant.value());
  dds::Participant& p = *n.participant;

  std::string error;
  const dds::TopicQos frame_qos =
      (options.live_frames ? dds::TopicQos::live(2) : dds::TopicQos::replay(16))
          .with_liveliness(dds::kFramesLiveliness);
  n.frames =
      take_or_fail(Impl::FrameSub::create(p, dds::kTopicFrames, frame_qos, 2), "frames", &error);
  n.end_of_stream =
      take_or_fail(Impl::EndSub::create(p, dds::kTopicEndOfStream, dds::TopicQos::latched(1)),
                   "end of stream", &error);
  n.poses = take_or_fail(Impl::PosePub::create(p, dds::kTopicPose, dds::TopicQos::live(8)), "poses",
                         &error);
  n.keyframes =
      take_or_fail(Impl::KeyframePub::create(p, dds::kTopicKeyframes,
                                             dds::TopicQos::latched(options.keyframe_history)),
                   "keyframes", &error);
  n.previews =
      take_or_fail(Impl::PreviewPub::create(p, dds::kTopicKeyframePreviews,
                                            dds::TopicQos::latched(options.keyframe_history)),
                   "keyframe previews", &error);
  n.graph = take_or_fail(Impl::GraphPub::create(p, dds::kTopicGraph, dds::TopicQos::latched(1)),
                         "graph", &error);
  n.acks = take_or_fail(Impl::AckPub::create(p, dds::kTopicFrameAck, dds::TopicQos::status()),
                        "frame acks", &error);
  n.status = take_or_fail(
      Impl::StatusPub::create(p, dds::kTopicSlamStatus, dds::TopicQos::status()), "status", &error);
  if (!error.empty()) return R::failure(error);
  n.log->info("on DDS domain {} (profile {}), frames QoS {}", options.domain, options.dds_profile,
              options.live_frames ? "live (best-effort)" : "replay (reliable)");
  return R(std::move(node));
}

void SlamNode::Impl::publish_ack(uint64_t seq, bool accepted, uint64_t stream_id) {
  ++frames_consumed;
  rgbd_msg::FrameAck ack;
  ack.seq(seq);
  ack.frames_consumed(frames_consumed);
  ack.accepted(accepted);
  ack.stream_id(stream_id);
  if (Status s = acks->publish(ack); !s) log->warn("frame ack {}: {}", seq, s.error());
}

void SlamNode::Impl::handle(rgbd_msg::RgbdFrame&& msg) {
  ++counters.received;
  const uint64_t seq = msg.seq();
  const uint64_t stream_id = msg.stream_id();
  const uint64_t streams_before = intake.streams();
  auto encoded = [&] {
    ScopedTimer t(timings, "convert");
    return dds::from_msg(std::move(msg));
  }();
  if (!encoded) {
    intake.reject(seq, reject::kUnknownCodec);
    log->warn("frame {} rejected ({}): {}", seq, reject::kUnknownCodec, encoded.error());
    publish_ack(seq, false, stream_id);
    return;
  }
  FrameIntake::Rejection rejection;
  auto frame = [&] {
    ScopedTimer t(timings, "decode");
    return intake.admit(*encoded, &rejection);
  }();
  if (intake.streams() > streams_before && streams_before > 0) {
    // A restarted agent: the map, the trajectory and the back-end carry on.
    log->warn(
        "a new agent stream (id {:016x}) starts at its frame {}; the previous one ended "
        "without an end of stream",
        stream_id, seq);
    if (eos && eos->stream_id() != stream_id) eos.reset();
  }
  if (!frame) {
    log->warn("frame {} rejected ({}): {}", seq, rejection.reason, rejection.detail);
    publish_ack(seq, false, stream_id);
    return;
  }
  if (!pipeline) {
    const CameraIntrinsics& camera = *intake.camera();
    log->info("stream starts at frame {}: {}x{} fx {} fy {} cx {} cy {}", seq, camera.width,
              camera.height, camera.fx, camera.fy, camera.cx, camera.cy);
    RobotDescription robot;
    if (options.robot) {
      robot = *options.robot;
    } else if (encoded->mounting) {
      robot.name = "the agent's";
      robot.T_base_camera = encoded->mounting->T_base_camera;
      robot.gravity_from_mounting = encoded->mounting->gravity_from_mounting;
    }
    log->info("map frame: robot '{}' ({}), gravity from the {}", robot.name,
              options.robot       ? "--robot"
              : encoded->mounting ? "sent by the agent"
                                  : "hand-held",
              robot.gravity_from_mounting ? "mounting" : "accelerometer, if any");
    pipeline = std::make_unique<SlamPipeline>(config, camera, false, std::move(robot));
  }
  const FrameResult result = [&] {
    ScopedTimer t(timings, "slam");
    return pipeline->process(*frame);
  }();
  if (result.status == TrackingStatus::kLost) log->warn("frame {} lost: {}", seq, result.failure);
  const MapFrame& map_frame = pipeline->map_frame();
  if (!pipeline->map_frame_status() && !map_frame_refusal_logged) {
    log->error("the map frame refuses this robot: {}", pipeline->map_frame_status().error());
    map_frame_refusal_logged = true;
  }

  ScopedTimer t(timings, "publish");
  PoseRecord pose;
  pose.seq = seq;
  pose.stamp_ns = result.stamp_ns;
  const Pose T_world_cam = pipeline->optimized_pose(result);
  pose.T_world_cam = map_frame.T_map_camera(T_world_cam);
  pose.T_map_base = map_frame.T_map_base(T_world_cam);
  pose.frame_id = map_frame.robot().map_frame;
  pose.gravity_aligned = map_frame.gravity_aligned();
  pose.state = to_state(result.status);
  pose.keyframe_id = static_cast<int64_t>(result.reference_keyframe);
  pose.map_matches = static_cast<uint32_t>(result.map_matches < 0 ? 0 : result.map_matches);
  if (Status s = poses->publish(dds::to_msg(pose)); s) {
    ++counters.poses_published;
  } else {
    log->warn("pose {}: {}", seq, s.error());
  }
  if (result.is_keyframe) {
    // The preview first: it needs the decoded frame, the keyframe takes the bytes.
    auto preview = make_keyframe_preview(*frame, encoded->camera, options.preview_step);
    if (preview) {
      preview->id = static_cast<int64_t>(result.reference_keyframe);
      preview->T_world_cam = map_frame.T_map_camera(result.T_world_cam);
      if (Status s = previews->publish(dds::to_msg(*preview)); s) {
        ++counters.previews_published;
      } else {
        log->warn("keyframe preview {}: {}", preview->id, s.error());
      }
    } else {
      log->warn("keyframe preview {}: {}", result.reference_keyframe, preview.error());
    }
    KeyframeRecord keyframe;
    keyframe.id = static_cast<int64_t>(result.reference_keyframe);
    keyframe.T_world_cam = map_frame.T_map_camera(result.T_world_cam);
    keyframe.frame = std::move(*encoded);
    keyframe_stamps[keyframe.id] = keyframe.frame.stamp_ns;
    if (Status s = keyframes->publish(dds::to_msg(keyframe)); s) {
      ++counters.keyframes_published;
    } else {
      log->error("keyframe {}: {}", keyframe.id, s.error());
    }
  }
  publish_ack(seq, true, stream_id);
  // Up settled: the keyframes published in the provisional frame move.
  const bool frame_settled = map_frame.settled() && !map_frame_settled;
  if (frame_settled) {
    map_frame_settled = true;
    ++map_frame_epoch;
    log->info("map frame settled: gravity from {}", map_frame.gravity_source());
  }
  publish_graph_if_new(frame_settled);
}

void SlamNode::Impl::watch_agent_liveliness() {
  const uint64_t lost = frames->liveliness_lost();
  if (lost <= liveliness_lost_seen) return;
  liveliness_lost_seen = lost;
  if (eos && eos->stream_id() == intake.stream_id()) return;  // it ended properly
  ++agents_lost;
  log->warn(
      "the agent's liveliness ended after its frame {} without an end of stream (process "
      "died or link lost): keeping the map, waiting for a new stream",
      intake.last_seq() ? std::to_string(*intake.last_seq()) : std::string("none"));
}

void SlamNode::Impl::publish_graph_if_new(bool force) {
  if (!pipeline) return;
  const auto snapshot = pipeline->latest_snapshot();
  if (!snapshot || snapshot->T_world_kf.empty()) return;
  if (!force && snapshot->version <= published_graph_version) return;
  GraphRecord record;
  // Later than any graph of the provisional map frame.
  record.version = snapshot->version + map_frame_epoch;
  const Pose& T_map_world = pipeline->map_frame().T_map_world();
  record.stamp_ns = unix_time_ns();
  record.keyframes.reserve(snapshot->T_world_kf.size());
  for (const auto& [id, T_world_kf] : snapshot->T_world_kf) {
    const auto kf_id = static_cast<int64_t>(id);
    auto stamp = keyframe_stamps.find(kf_id);
    record.keyframes.push_back(
        {kf_id, stamp == keyframe_stamps.end() ? 0 : stamp->second, T_map_world * T_world_kf});
  }
  if (Status s = graph->publish(dds::to_msg(record)); s) {
    ++counters.graphs_published;
    published_graph_version = snapshot->version;
  } else {
    log->warn("graph version {}: {}", snapshot->version, s.error());
  }
}

ProcessStatusRecord SlamNode::Impl::status_record() const {
  ProcessStatusRecord s;
  s.process = "slam_server";
  s.stamp_ns = unix_time_ns();
  s.frames_in = counters.received;
  s.frames_out = counters.poses_published;
  // A frame pushed out of the live queue or lost inside DDS never reaches
  // the intake, so it is also a sequence gap: adding the two counted it
  // twice. The larger one still counts what leaves no gap (the stream's tail).
  s.dropped = std::max(intake.missing(), counters.dropped);
  s.rejected = intake.rejected();
  s.events["streams"] = intake.streams();
  s.events["agent_lost"] = agents_lost;
  if (pipeline) {
    // What the front-end went through: frames lost, found again against the
    // whole map, blurred; keyframes not made because the place was known or
    // the frame blurred; loops closed by appearance.
    const PipelineCounters& c = pipeline->counters();
    s.events["tracking_lost"] = c.lost;
    s.events["relocalized"] = c.relocalizations;
    s.events["keyframe_revisits"] = c.revisits;
    s.events["blurred_frames"] = c.blurred;
    s.events["keyframes_deferred_blurred"] = c.deferred_keyframes;
    s.events["loops_closed"] = c.loop_closures;
    s.events["reanchored"] = c.reanchored;
    // Frames whose accelerometer contradicted the robot's mounting.
    s.events["gravity_refused"] = c.gravity_refused;
  }
  return s;
}

void SlamNode::Impl::publish_status() {
  if (Status s = status->publish(dds::to_msg(status_record())); !s)
    log->warn("status: {}", s.error());
}

bool SlamNode::Impl::stream_complete() const {
  if (!eos) return false;
  if (eos->frame_count() == 0)
    return intake.streams() == 0 || eos->stream_id() == intake.stream_id();
  if (eos->stream_id() != intake.stream_id()) return false;
  return intake.last_seq() && *intake.last_seq() >= eos->last_seq();
}

Status SlamNode::run(const std::atomic<bool>& stop) {
  Impl& n = *impl_;
  const auto start = Clock::now();
  auto last_status = start;
  auto last_report = start;
  auto last_frame = start;
  std::optional<Clock::time_point> eos_at;
  n.publish_status();
  n.log->info("waiting for frames on {}", dds::kTopicFrames);
  while (!stop) {
    if (auto msg = n.frames->take(20ms)) {
      n.handle(std::move(*msg));
      last_frame = Clock::now();
    }
    n.watch_agent_liveliness();
    // The newest end of stream counts; it ends only the stream it names.
    while (auto eos = n.end_of_stream->take(0ms)) {
      n.eos = *eos;
      eos_at = Clock::now();
      n.log->info("end of stream announced: {} frames, last seq {}", eos->frame_count(),
                  eos->last_seq());
    }
    const auto now = Clock::now();
    n.counters.dropped = n.frames->counters().dropped + n.frames->counters().lost;
    n.counters.missing = n.intake.missing();
    if (n.eos && n.stream_complete()) break;
    if (n.eos && n.eos->stream_id() == n.intake.stream_id() &&
        now - std::max(*eos_at, last_frame) > seconds_to_ms(n.options.end_grace_s)) {
      n.log->warn("end of stream: frames up to seq {} announced, last seen {}; not waiting longer",
                  n.eos->last_seq(),
                  n.intake.last_seq() ? std::to_string(*n.intake.last_seq()) : std::string("none"));
      break;
    }
    if (n.options.idle_timeout_s > 0.0 && n.counters.received > 0 &&
        now - last_frame > seconds_to_ms(n.options.idle_timeout_s)) {
      n.log->warn("no frame for {:.1f} s: stopping", n.options.idle_timeout_s);
      break;
    }
    if (now - last_status > seconds_to_ms(n.options.status_period_s)) {
      n.publish_status();
      last_status = now;
    }
    if (now - last_report > 2s && n.pipeline) {
      const double s = std::chrono::duration<double>(now - start).count();
      n.log->info("frame {}: {} received ({:.1f}/s), {} keyframes, {} rejected, {} missing",
                  n.intake.last_seq() ? *n.intake.last_seq() : 0, n.counters.received,
                  n.counters.received / s, n.counters.keyframes_published,
                  n.intake.rejected_total(), n.intake.missing());
      last_report = now;
    }
  }
  if (stop) n.log->warn("stop requested: finishing with the frames processed so far");
  // Frames already taken by DDS but not yet processed are part of the stream.
  if (!stop) {
    while (auto msg = n.frames->take(0ms)) n.handle(std::move(*msg));
  }
  // What the end of stream announced and never came is missing too.
  if (n.eos && n.eos->stream_id() == n.intake.stream_id() && n.eos->frame_count() > 0) {
    n.intake.close_stream(n.eos->last_seq());
    n.counters.missing = n.intake.missing();
  }
  n.counters.end_of_stream = n.eos.has_value();
  n.counters.expected_frames = n.eos ? n.eos->frame_count() : 0;

  if (n.pipeline) {
    ScopedTimer t(n.timings, "final solve");
    if (Status finished = n.pipeline->finish(); !finished)
      n.log->warn("final optimization: {}", finished.error());
    n.publish_graph_if_new(true);
  }
  n.publish_status();
  // Late readers of keyframes and graph must get everything before we leave.
  if (Status s = n.keyframes->wait_for_acknowledgments(5s); !s)
    n.log->warn("keyframes not acknowledged by every reader: {}", s.error());
  if (Status s = n.previews->wait_for_acknowledgments(2s); !s)
    n.log->warn("keyframe previews not acknowledged by every reader: {}", s.error());
  if (Status s = n.graph->wait_for_acknowledgments(5s); !s)
    n.log->warn("graph not acknowledged by every reader: {}", s.error());
  if (Status s = n.status->wait_for_acknowledgments(2s); !s)
    n.log->warn("status not acknowledged by every reader: {}", s.error());
  if (!n.pipeline) return Status::failure("no frame was accepted");
  return Status::success();
}

Trajectory SlamNode::trajectory() const {
  return impl_->pipeline ? impl_->pipeline->trajectory() : Trajectory{};
}
SlamNodeCounters SlamNode::counters() const {
  return impl_->counters;
}
ProcessStatusRecord SlamNode::status() const {
  return impl_->status_record();
}
const SlamPipeline* SlamNode::pipeline() const {
  return impl_->pipeline.get();
}
const StageTimings& SlamNode::timings() const {
  return impl_->timings;
}

}  // namespace rgbd::slam
