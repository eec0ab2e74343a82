#include "sensor_agent/frame_producer.hpp"

#include <cctype>
#include <filesystem>
#include <utility>

#include "common/logging.hpp"
#include "common/robot_description.hpp"
#include "common/sharpness.hpp"
#include "common/sim/synthetic_source.hpp"
#include "common/sources/tum_folder_source.hpp"
#include "sensor_agent/openni2_source.hpp"
#include "sensor_agent/recording/recording.hpp"

namespace rgbd::agent {

namespace {

namespace fs = std::filesystem;

std::shared_ptr<spdlog::logger> logger() {
  return get_logger("agent.producer");
}

constexpr int64_t kDefaultFramePeriodNs = 33'333'333;  // 30 Hz, when a pass has one frame

ProducedItem bad_item(std::string error) {
  ProducedItem item;
  item.kind = ProducedItem::Kind::kBad;
  item.error = std::move(error);
  return item;
}

// Decoded frames from a FrameSource, scored and encoded here.
class EncodingProducer : public FrameProducer {
 public:
  EncodingProducer(std::function<Result<std::unique_ptr<FrameSource>>()> open_source,
                   std::unique_ptr<FrameSource> first, const codec::FrameEncoding& encoding,
                   std::string camera_id, bool loop)
      : open_source_(std::move(open_source)),
        source_(std::move(first)),
        encoding_(encoding),
        camera_id_(std::move(camera_id)) {
    loop_ = loop;
  }

  std::string describe() const override {
    return source_->describe() + "; colour " + codec::to_string(encoding_.color_codec) + " q" +
           std::to_string(encoding_.color_quality) + ", depth " +
           codec::to_string(encoding_.depth_codec);
  }
  std::optional<size_t> size_hint() const override { return source_->size_hint(); }
  const std::string& camera_id() const override { return camera_id_; }

 protected:
  ProducedItem next_raw(StageTimings& timings) override {
    SourceItem item;
    {
      ScopedTimer timer(timings, "read");
      item = source_->next();
    }
    if (item.kind == SourceItem::Kind::kEnd) return ProducedItem{};
    if (item.kind == SourceItem::Kind::kBadFrame) return bad_item(std::move(item.error));
    {
      ScopedTimer timer(timings, "sharpness");
      item.frame.sharpness = sharpness_score(item.frame.color);
    }
    Result<codec::EncodedFrame> encoded = [&] {
      ScopedTimer timer(timings, "encode");
      return codec::encode_frame(item.frame, source_->camera(), encoding_, camera_id_);
    }();
    if (!encoded) return bad_item("encode failed: " + encoded.error());
    ProducedItem out;
    out.kind = ProducedItem::Kind::kFrame;
    out.frame = std::move(encoded.value());
    return out;
  }

  Status restart() override {
    if (!open_source_) return Status::failure("this source cannot start again");
    auto reopened = open_source_();
    if (!reopened) return Status::failure(reopened.error());
    source_ = std::move(reopened.value());
    return Status::success();
  }

 private:
  std::function<Result<std::unique_ptr<FrameSource>>()> open_source_;
  std::unique_ptr<FrameSource> source_;
  codec::FrameEncoding encoding_;
  std::string camera_id_;
};

// Frames a previous run recorded, passed on as they were encoded: no decode,
// no re-encode, stamps and sharpness kept (only the sequence is renumbered).
class RecordingProducer : public FrameProducer {
 public:
  RecordingProducer(std::unique_ptr<RecordingReader> reader, std::string path,
                    std::string camera_id, bool loop)
      : reader_(std::move(reader)),
        path_(std::move(path)),
        override_id_(!camera_id.empty()),
        camera_id_(override_id_ ? std::move(camera_id) : reader_->info().camera_id) {
    loop_ = loop;
  }

  std::string describe() const override {
    const RecordingInfo& info = reader_->info();
    return "recording '" + path_ + "' (" + std::to_string(info.frame_count) + " frames from " +
           (info.source.empty() ? std::string("an unnamed source") : info.source) +
           "), passed through as encoded";
  }
  std::optional<size_t> size_hint() const override {
    const uint64_t n = reader_->info().frame_count;
    return n > 0 ? std::optional<size_t>(n) : std::nullopt;
  }
  const std::string& camera_id() const override { return camera_id_; }

 protected:
  ProducedItem next_raw(StageTimings& timings) override {
    Result<std::optional<codec::EncodedFrame>> next = [&] {
      ScopedTimer timer(timings, "read");
      return reader_->next();
    }();
    if (!next) return bad_item("damaged record: " + next.error());
    if (!next->has_value()) return ProducedItem{};
    ProducedItem out;
    out.kind = ProducedItem::Kind::kFrame;
    out.frame = std::move(**next);
    // An explicit camera id wins over the recorded one; the bytes stay as they are.
    if (override_id_) out.frame.camera_id = camera_id_;
    return out;
  }

  Status restart() override { return reader_->rewind(); }

 private:
  std::unique_ptr<RecordingReader> reader_;
  std::string path_;
  bool override_id_;
  std::string camera_id_;
};

std::string base_name(const std::string& path) {
  fs::path p(path);
  while (!p.empty() && p.filename().empty()) p = p.parent_path();  // "dir/" has no filename
  return p.filename().string();
}

}  // namespace

ProducedItem FrameProducer::next(StageTimings& timings) {
  for (;;) {
    ProducedItem item = next_raw(timings);
    if (item.kind == ProducedItem::Kind::kBad) return item;
    if (item.kind == ProducedItem::Kind::kEnd) {
      // A pass without one good frame would loop forever without sending.
      if (!loop_ || pass_frames_ == 0 || !pass_first_stamp_) return item;
      const int64_t span = pass_last_stamp_ - *pass_first_stamp_;
      const int64_t period =
          pass_frames_ > 1 ? span / static_cast<int64_t>(pass_frames_ - 1) : kDefaultFramePeriodNs;
      if (Status s = restart(); !s) {
        logger()->error("cannot start the source again for the next loop: {}", s.error());
        return item;
      }
      // The next pass starts one frame period after this one ended.
      stamp_offset_ns_ += span + period;
      pass_first_stamp_.reset();
      pass_frames_ = 0;
      logger()->debug("source restarted (loop), stamps offset by {} ns", stamp_offset_ns_);
      continue;
    }
    const int64_t raw_stamp = item.frame.stamp_ns;
    if (!pass_first_stamp_) pass_first_stamp_ = raw_stamp;
    pass_last_stamp_ = raw_stamp;
    ++pass_frames_;
    item.frame.stamp_ns += stamp_offset_ns_;
    item.frame.depth_stamp_ns += stamp_offset_ns_;
    item.frame.sequence = next_sequence_++;
    if (mounting_) item.frame.mounting = mounting_;
    return item;
  }
}

std::string bad_frame_reason(const std::string& error) {
  const auto has = [&](const char* needle) { return error.find(needle) != std::string::npos; };
  if (error.rfind("encode failed", 0) == 0) return "encode failed";
  if (error.rfind("damaged record", 0) == 0) return "damaged record";
  if (has("has no depth frame") || has("has no colour frame")) return "unpaired frame";
  if (has("no frame from")) return "source timeout";
  if (has("cannot read") || has("could not be read")) return "unreadable frame";
  if (has("does not match") || has("image size")) return "image size mismatch";
  if (has("has format")) return "wrong pixel format";
  if (has("too few for")) return "short frame";
  if (has("is invalid")) return "invalid frame";
  // Anything else: digits collapsed, so stamps and numbers do not split the count.
  std::string key;
  for (char ch : error) {
    if (std::isdigit(static_cast<unsigned char>(ch))) {
      if (key.empty() || key.back() != '#') key += '#';
    } else {
      key += ch;
    }
    if (key.size() >= 60) break;
  }
  return key.empty() ? "unknown" : key;
}

std::unique_ptr<FrameProducer> make_encoding_producer(
    std::function<Result<std::unique_ptr<FrameSource>>()> open_source,
    std::unique_ptr<FrameSource> first, const codec::FrameEncoding& encoding, std::string camera_id,
    bool loop) {
  return std::make_unique<EncodingProducer>(std::move(open_source), std::move(first), encoding,
                                            std::move(camera_id), loop);
}

Result<std::unique_ptr<FrameProducer>> open_producer(const AgentConfig& config) {
  using R = Result<std::unique_ptr<FrameProducer>>;
  const SourceSpec spec = config.source_spec();
  std::string camera_id = config.camera_id;

  if (spec.kind == SourceSpec::Kind::kRecording) {
    if (config.camera != "auto")
      logger()->warn("camera '{}' ignored: a recording carries its own intrinsics", config.camera);
    auto reader = RecordingReader::open(spec.argument);
    if (!reader) return R::failure(reader.error());
    return std::unique_ptr<FrameProducer>(std::make_unique<RecordingProducer>(
        std::move(reader.value()), spec.argument, camera_id, config.loop));
  }

  codec::FrameEncoding encoding;
  encoding.color_codec = codec::ColorCodec::kJpeg;
  encoding.color_quality = config.jpeg_quality;
  encoding.depth_codec = config.depth_codec_value();

  std::function<Result<std::unique_ptr<FrameSource>>()> open;
  bool loop = config.loop;
  switch (spec.kind) {
    case SourceSpec::Kind::kOpenNI2Device:
    case SourceSpec::Kind::kOniFile: {
      OpenNI2Source::Options options;
      options.camera = config.camera;
      options.read_timeout_ms = config.openni2.read_timeout_ms;
      if (spec.kind == SourceSpec::Kind::kOniFile) {
        options.uri = spec.argument;
        // The file device loops by itself and keeps the stamps rising.
        options.repeat = config.loop;
        loop = false;
        if (camera_id.empty()) camera_id = "oni:" + fs::path(spec.argument).stem().string();
      } else if (camera_id.empty()) {
        camera_id = "openni2";
      }
      open = [options]() -> Result<std::unique_ptr<FrameSource>> {
        auto source = OpenNI2Source::open(options);
        if (!source) return Result<std::unique_ptr<FrameSource>>::failure(source.error());
        return std::unique_ptr<FrameSource>(std::move(source.value()));
      };
      break;
    }
    case SourceSpec::Kind::kTumFolder: {
      TumFolderSource::Options options;
      options.camera_preset = config.camera;
      const std::string folder = spec.argument;
      if (camera_id.empty()) camera_id = "tum:" + base_name(folder);
      open = [folder, options]() -> Result<std::unique_ptr<FrameSource>> {
        auto source = TumFolderSource::open(folder, options);
        if (!source) return Result<std::unique_ptr<FrameSource>>::failure(source.error());
        return std::unique_ptr<FrameSource>(std::move(source.value()));
      };
      break;
    }
    case SourceSpec::Kind::kSynthetic: {
      SyntheticSource::Options options;
      options.scene = spec.argument;
      options.frames = config.synthetic.frames;
      options.seed = config.synthetic.seed;
      options.noise = config.synthetic.noise;
      options.blur = config.synthetic.blur;
      if (config.camera != "auto") options.camera_preset = config.camera;
      if (camera_id.empty()) camera_id = "synthetic:" + spec.argument;
      open = [options]() -> Result<std::unique_ptr<FrameSource>> {
        auto source = SyntheticSource::open(options);
        if (!source) return Result<std::unique_ptr<FrameSource>>::failure(source.error());
        return std::unique_ptr<FrameSource>(std::move(source.value()));
      };
      break;
    }
    case SourceSpec::Kind::kRecording:
      break;  // handled above
  }
  auto first = open();
  if (!first) return R::failure(first.error());
  // The robot the camera rides on: the configured description, else the
  // folder's or the scene's own.
  std::optional<RobotDescription> robot;
  if (!config.robot.empty()) {
    auto loaded = RobotDescription::load(config.robot);
    if (!loaded) return R::failure(loaded.error());
    robot = *loaded;
  } else if (spec.kind == SourceSpec::Kind::kTumFolder) {
    auto found = find_robot_description(spec.argument);
    if (!found) return R::failure(found.error());
    robot = *found;
  } else if (spec.kind == SourceSpec::Kind::kSynthetic) {
    robot = SyntheticSource::robot(spec.argument);
  }
  auto producer = make_encoding_producer(loop ? open : nullptr, std::move(first.value()), encoding,
                                         camera_id, loop);
  if (robot) {
    logger()->info("robot '{}': the camera's mounting goes with every frame", robot->name);
    producer->set_mounting(
        codec::EncodedFrame::Mounting{robot->T_base_camera, robot->gravity_from_mounting});
  }
  return producer;
}

}  // namespace rgbd::agent
