#include "sensor_agent/openni2_source.hpp"

#include <OpenNI.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "common/logging.hpp"
#include "common/timing.hpp"

namespace rgbd::agent {

namespace fs = std::filesystem;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kColor = 0;
constexpr int kDepth = 1;
// Nominal frame period, used only to keep stamps increasing across a loop of a file.
constexpr int64_t kFramePeriodUs = 33'333;
// Queued frames per stream before the oldest is given up as unpaired: a partner
// more than this many frames late is not coming.
constexpr size_t kMaxQueued = 4;

std::shared_ptr<spdlog::logger> logger() {
  static auto log = get_logger("agent.openni2");
  return log;
}

std::string extended_error() {
  // OpenNI2's text carries tabs and newlines meant for a console.
  const char* raw = openni::OpenNI::getExtendedError();
  std::string text = raw != nullptr ? raw : "";
  const size_t first = text.find_first_not_of(" \t\r\n");
  if (first == std::string::npos) return "no details from OpenNI2";
  const size_t last = text.find_last_not_of(" \t\r\n");
  return text.substr(first, last - first + 1);
}

// OpenNI2's context is process-wide and reference-counted by the library, but
// shutting it down while another source (or a probe in the same process) still
// has a device open breaks that device; so it is initialised once and left to
// the process exit.
Status initialize_openni() {
  static std::mutex mutex;
  static bool done = false;
  static std::string error;
  std::lock_guard<std::mutex> lock(mutex);
  if (!done) {
    done = true;
    if (openni::OpenNI::initialize() != openni::STATUS_OK)
      error = "OpenNI2 initialisation failed: " + extended_error();
  }
  if (!error.empty()) return Status::failure(error);
  return Status::success();
}

const char* pixel_format_name(openni::PixelFormat format) {
  switch (format) {
    case openni::PIXEL_FORMAT_DEPTH_1_MM:
      return "1 mm";
    case openni::PIXEL_FORMAT_DEPTH_100_UM:
      return "100 um";
    case openni::PIXEL_FORMAT_SHIFT_9_2:
      return "shift 9.2";
    case openni::PIXEL_FORMAT_SHIFT_9_3:
      return "shift 9.3";
    case openni::PIXEL_FORMAT_RGB888:
      return "RGB888";
    case openni::PIXEL_FORMAT_YUV422:
      return "YUV422";
    case openni::PIXEL_FORMAT_GRAY8:
      return "gray8";
    case openni::PIXEL_FORMAT_GRAY16:
      return "gray16";
    case openni::PIXEL_FORMAT_JPEG:
      return "JPEG";
    case openni::PIXEL_FORMAT_YUYV:
      return "YUYV";
  }
  return "unknown";
}

std::string mode_text(const openni::VideoMode& mode) {
  return std::to_string(mode.getResolutionX()) + "x" + std::to_string(mode.getResolutionY()) + "@" +
         std::to_string(mode.getFps()) + " " + pixel_format_name(mode.getPixelFormat());
}

// Picks 640x480 at 30 Hz in the wanted format when the sensor offers it; the
// driver's default mode is often 320x240 or a different rate.
std::optional<openni::VideoMode> find_mode(const openni::SensorInfo* info,
                                           openni::PixelFormat format) {
  if (info == nullptr) return std::nullopt;
  const openni::Array<openni::VideoMode>& modes = info->getSupportedVideoModes();
  std::optional<openni::VideoMode> fallback;
  for (int i = 0; i < modes.getSize(); ++i) {
    const openni::VideoMode& mode = modes[i];
    if (mode.getPixelFormat() != format || mode.getResolutionX() != 640 ||
        mode.getResolutionY() != 480)
      continue;
    if (mode.getFps() == 30) return mode;
    if (!fallback) fallback = mode;
  }
  return fallback;
}

// Focal length in pixels of a field of view (radians) across `pixels`.
double focal_from_fov(int pixels, double fov_rad) {
  return pixels / (2.0 * std::tan(fov_rad / 2.0));
}

}  // namespace

struct OpenNI2Source::Impl {
  openni::Device device;
  openni::VideoStream color;
  openni::VideoStream depth;
  openni::VideoFrameRef frame;
  bool device_open = false;

  ~Impl() {
    // Streams stop before the device closes, as OpenNI2 requires.
    if (color.isValid()) {
      color.stop();
      color.destroy();
    }
    if (depth.isValid()) {
      depth.stop();
      depth.destroy();
    }
    if (device_open) device.close();
  }
};

OpenNI2Source::OpenNI2Source() : impl_(std::make_unique<Impl>()) {}

OpenNI2Source::~OpenNI2Source() = default;

Result<std::unique_ptr<OpenNI2Source>> OpenNI2Source::open(const Options& options) {
  using R = Result<std::unique_ptr<OpenNI2Source>>;
  if (options.read_timeout_ms <= 0) return R::failure("read_timeout_ms must be positive");
  if (options.max_pair_dt_us <= 0) return R::failure("max_pair_dt_us must be positive");
  if (!(options.speed == -1.0f || options.speed > 0.0f))
    return R::failure("playback speed must be -1 (as fast as read) or positive (1 = real time)");

  const bool want_file = !options.uri.empty();
  if (want_file) {
    // Checked here because OpenNI2 says only "Couldn't open device" for all of these.
    std::error_code ec;
    if (!fs::exists(options.uri, ec))
      return R::failure("OpenNI2 recording '" + options.uri + "' not found");
    if (!fs::is_regular_file(options.uri, ec))
      return R::failure("OpenNI2 recording '" + options.uri + "' is not a regular file");
    std::ifstream probe(options.uri, std::ios::binary);
    if (!probe) return R::failure("OpenNI2 recording '" + options.uri + "' cannot be read");
  }

  const Status init = initialize_openni();
  if (!init) return R::failure(init.error());

  std::unique_ptr<OpenNI2Source> source(new OpenNI2Source());
  source->options_ = options;
  Impl& impl = *source->impl_;

  // OpenNI2 keeps every file device it ever opened in its device list, and
  // open(ANY_DEVICE) would pick such a recording; so a live device is looked up
  // by hand, skipping the OniFile driver's entries.
  std::string device_uri;
  if (!want_file) {
    openni::Array<openni::DeviceInfo> devices;
    openni::OpenNI::enumerateDevices(&devices);
    for (int i = 0; i < devices.getSize() && device_uri.empty(); ++i) {
      const std::string uri = devices[i].getUri();
      std::error_code ec;
      if (std::string(devices[i].getName()) == "oni File" || fs::is_regular_file(uri, ec)) continue;
      device_uri = uri;
    }
    if (device_uri.empty())
      return R::failure(
          "no OpenNI2 device found (is the camera plugged in and its driver installed?)");
  }
  if (impl.device.open(want_file ? options.uri.c_str() : device_uri.c_str()) != openni::STATUS_OK) {
    if (want_file)
      return R::failure("cannot open OpenNI2 recording '" + options.uri +
                        "' (not an .oni file, or damaged): " + extended_error());
    return R::failure(
        "cannot open the OpenNI2 device '" + device_uri +
        "' (in use by another program, or no permission on its USB node?): " + extended_error());
  }
  impl.device_open = true;
  source->is_file_ = impl.device.isFile();

  if (source->is_file_) {
    // Before the streams start, or the file device loops at real-time speed.
    openni::PlaybackControl* playback = impl.device.getPlaybackControl();
    if (playback == nullptr) return R::failure("the OpenNI2 file device has no playback control");
    if (playback->setRepeatEnabled(options.repeat) != openni::STATUS_OK)
      logger()->warn("cannot set repeat on '{}': {}", options.uri, extended_error());
    if (playback->setSpeed(options.speed) != openni::STATUS_OK)
      logger()->warn("cannot set playback speed on '{}': {}", options.uri, extended_error());
  }

  const std::string what =
      source->is_file_ ? "recording '" + options.uri + "'" : std::string("the OpenNI2 device");
  if (!impl.device.hasSensor(openni::SENSOR_DEPTH))
    return R::failure(what + " has no depth stream");
  if (!impl.device.hasSensor(openni::SENSOR_COLOR))
    return R::failure(what + " has no colour stream");
  // Both streams are created (and later started) together: the file device
  // delivers nothing to a stream created after another has been read.
  if (impl.depth.create(impl.device, openni::SENSOR_DEPTH) != openni::STATUS_OK)
    return R::failure("cannot create the depth stream of " + what + ": " + extended_error());
  if (impl.color.create(impl.device, openni::SENSOR_COLOR) != openni::STATUS_OK)
    return R::failure("cannot create the colour stream of " + what + ": " + extended_error());

  std::string registration = "as recorded (the file device cannot register)";
  bool registered = false;
  if (!source->is_file_) {
    // The file device refuses mode and mirroring changes, so only a live device is configured.
    if (auto mode = find_mode(impl.device.getSensorInfo(openni::SENSOR_DEPTH),
                              openni::PIXEL_FORMAT_DEPTH_1_MM)) {
      if (impl.depth.setVideoMode(*mode) != openni::STATUS_OK)
        logger()->warn("depth mode {} refused: {}", mode_text(*mode), extended_error());
    }
    if (auto mode = find_mode(impl.device.getSensorInfo(openni::SENSOR_COLOR),
                              openni::PIXEL_FORMAT_RGB888)) {
      if (impl.color.setVideoMode(*mode) != openni::STATUS_OK)
        logger()->warn("colour mode {} refused: {}", mode_text(*mode), extended_error());
    }
    if (options.disable_mirroring) {
      for (openni::VideoStream* stream : {&impl.depth, &impl.color}) {
        if (stream->isPropertySupported(openni::STREAM_PROPERTY_MIRRORING) &&
            stream->setMirroringEnabled(false) != openni::STATUS_OK)
          logger()->info("mirroring cannot be switched off; images are flipped here instead");
      }
    }
    registration = "off";
    if (options.register_depth_to_color) {
      if (impl.device.isImageRegistrationModeSupported(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR) &&
          impl.device.setImageRegistrationMode(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR) ==
              openni::STATUS_OK) {
        registration = "depth to colour (driver)";
        registered = true;
      } else {
        logger()->warn(
            "the device refuses depth-to-colour registration ({}); depth stays in "
            "the depth camera's geometry",
            extended_error());
        registration = "refused by the device";
      }
    }
    // Lets the driver deliver depth and colour of the same instant; pairing by
    // timestamp below still decides.
    if (impl.device.setDepthColorSyncEnabled(true) != openni::STATUS_OK)
      logger()->debug("depth/colour sync not available: {}", extended_error());
  } else if (options.register_depth_to_color) {
    logger()->info(
        "'{}': the file device does not support depth-to-colour registration; the "
        "recording is read as stored",
        options.uri);
  }

  if (impl.depth.start() != openni::STATUS_OK)
    return R::failure("cannot start the depth stream of " + what + ": " + extended_error());
  if (impl.color.start() != openni::STATUS_OK)
    return R::failure("cannot start the colour stream of " + what + ": " + extended_error());

  const openni::VideoMode depth_mode = impl.depth.getVideoMode();
  const openni::VideoMode color_mode = impl.color.getVideoMode();
  if (depth_mode.getPixelFormat() != openni::PIXEL_FORMAT_DEPTH_1_MM &&
      depth_mode.getPixelFormat() != openni::PIXEL_FORMAT_DEPTH_100_UM)
    return R::failure(what + ": depth stream format " +
                      pixel_format_name(depth_mode.getPixelFormat()) +
                      " is not supported (need 1 mm or 100 um)");
  if (color_mode.getPixelFormat() != openni::PIXEL_FORMAT_RGB888)
    return R::failure(what + ": colour stream format " +
                      pixel_format_name(color_mode.getPixelFormat()) +
                      " is not supported (need RGB888)");
  if (depth_mode.getResolutionX() != color_mode.getResolutionX() ||
      depth_mode.getResolutionY() != color_mode.getResolutionY())
    return R::failure(what + ": depth " + mode_text(depth_mode) + " and colour " +
                      mode_text(color_mode) + " differ in size; a registered pair needs one size");

  // Mirroring that could not be switched off (a file never can) is undone in
  // convert(), so that pixel u maps to the ray of a right-handed pinhole camera.
  source->flip_depth_ = impl.depth.getMirroringEnabled();
  source->flip_color_ = impl.color.getMirroringEnabled();

  // Intrinsics.
  const int width = depth_mode.getResolutionX();
  const int height = depth_mode.getResolutionY();
  if (options.intrinsics) {
    source->camera_ = *options.intrinsics;
    source->camera_origin_ = "given";
  } else if (options.camera != "auto") {
    auto camera = load_camera(options.camera);
    if (!camera) return R::failure(camera.error());
    source->camera_ = *camera;
    source->camera_origin_ = "camera '" + options.camera + "'";
  } else {
    // With the driver's registration the depth lies in the colour camera's
    // geometry, so the colour FOV is the right one. A recording stores no colour
    // FOV (OpenNI2 reports 0; see data/openni2/README.txt): there the depth FOV
    // stands for the pair - the Kinect's two cameras differ by about 1 degree.
    double hfov = 0.0;
    double vfov = 0.0;
    const char* origin = "";
    if (registered && impl.color.getHorizontalFieldOfView() > 0.0f &&
        impl.color.getVerticalFieldOfView() > 0.0f) {
      hfov = impl.color.getHorizontalFieldOfView();
      vfov = impl.color.getVerticalFieldOfView();
      origin = "colour stream FOV";
    } else if (impl.depth.getHorizontalFieldOfView() > 0.0f &&
               impl.depth.getVerticalFieldOfView() > 0.0f) {
      hfov = impl.depth.getHorizontalFieldOfView();
      vfov = impl.depth.getVerticalFieldOfView();
      origin = "depth stream FOV";
    }
    source->camera_ = *camera_preset("kinect");
    if (hfov > 0.0 && vfov > 0.0 && hfov < kPi && vfov < kPi) {
      source->camera_.width = width;
      source->camera_.height = height;
      source->camera_.fx = focal_from_fov(width, hfov);
      source->camera_.fy = focal_from_fov(height, vfov);
      source->camera_.cx = (width - 1) / 2.0;
      source->camera_.cy = (height - 1) / 2.0;
      source->camera_.distortion = {0, 0, 0, 0, 0};
      source->camera_origin_ = origin;
    } else {
      source->camera_origin_ = "preset 'kinect' (the streams report no FOV)";
    }
  }
  // convert() always delivers millimetres, whatever the camera file said.
  source->camera_.depth_units_per_metre = 1000.0;
  if (source->camera_.width != width || source->camera_.height != height)
    return R::failure("the camera is " + std::to_string(source->camera_.width) + "x" +
                      std::to_string(source->camera_.height) + " but " + what + " delivers " +
                      std::to_string(width) + "x" + std::to_string(height));
  if (Status valid = source->camera_.validate(); !valid) return R::failure(valid.error());

  if (source->is_file_) {
    openni::PlaybackControl* playback = impl.device.getPlaybackControl();
    source->frames_total_depth_ = playback->getNumberOfFrames(impl.depth);
    source->frames_total_color_ = playback->getNumberOfFrames(impl.color);
  }
  source->base_wall_ns_ = unix_time_ns();

  char intrinsics[160];
  std::snprintf(intrinsics, sizeof intrinsics, "fx %.1f fy %.1f cx %.1f cy %.1f",
                source->camera_.fx, source->camera_.fy, source->camera_.cx, source->camera_.cy);
  const openni::DeviceInfo& info = impl.device.getDeviceInfo();
  source->description_ =
      (source->is_file_ ? "OpenNI2 recording '" + options.uri + "'"
                        : std::string("OpenNI2 device '") + info.getName() + "' (" +
                              info.getVendor() + ", " + info.getUri() + ")") +
      ": depth " + mode_text(depth_mode) + ", colour " + mode_text(color_mode) +
      (source->is_file_ ? ", " + std::to_string(source->frames_total_depth_) + " + " +
                              std::to_string(source->frames_total_color_) + " frames"
                        : std::string()) +
      ", registration " + registration + ", mirrored " +
      (source->flip_color_ || source->flip_depth_ ? "(flipped here)" : "no") + ", intrinsics " +
      intrinsics + " from " + source->camera_origin_;
  logger()->info("{}", source->description_);
  return source;
}

std::optional<size_t> OpenNI2Source::size_hint() const {
  if (!is_file_ || options_.repeat || frames_total_color_ <= 0 || frames_total_depth_ <= 0)
    return std::nullopt;
  return static_cast<size_t>(std::min(frames_total_color_, frames_total_depth_));
}

std::string OpenNI2Source::describe() const {
  return description_;
}

OpenNI2Source::Pending OpenNI2Source::convert(bool is_depth) {
  Pending out;
  const openni::VideoFrameRef& frame = impl_->frame;
  const int stream = is_depth ? kDepth : kColor;
  int64_t raw_us = static_cast<int64_t>(frame.getTimestamp());
  // A looping file (repeat on) restarts its clock; keep its timestamps rising.
  // The first stream to wrap fixes the loop's offset and the other reuses it, so
  // the depth-to-colour gaps of the recording stay as they are.
  if (raw_us + loop_offset_us_[stream] < last_raw_us_[stream]) {
    const size_t loop = ++loops_[stream];
    if (loop_offsets_us_.size() < loop)
      loop_offsets_us_.push_back(last_raw_us_[stream] + kFramePeriodUs - raw_us);
    loop_offset_us_[stream] = loop_offsets_us_[loop - 1];
  }
  out.timestamp_us = raw_us + loop_offset_us_[stream];
  last_raw_us_[stream] = out.timestamp_us;

  const char* name = is_depth ? "depth" : "colour";
  const std::string where = std::string(name) + " frame " + std::to_string(frame.getFrameIndex()) +
                            " (" + std::to_string(raw_us) + " us)";
  if (!frame.isValid() || frame.getData() == nullptr) {
    out.error = where + " is invalid";
    return out;
  }
  const int width = frame.getWidth();
  const int height = frame.getHeight();
  const int stride = frame.getStrideInBytes();
  const openni::PixelFormat format = frame.getVideoMode().getPixelFormat();
  const int pixel_bytes = is_depth ? 2 : 3;
  if (width != camera_.width || height != camera_.height) {
    out.error = where + " is " + std::to_string(width) + "x" + std::to_string(height) +
                ", the camera " + std::to_string(camera_.width) + "x" +
                std::to_string(camera_.height);
    return out;
  }
  if (stride < width * pixel_bytes ||
      static_cast<int64_t>(frame.getDataSize()) < static_cast<int64_t>(stride) * height) {
    out.error = where + " holds " + std::to_string(frame.getDataSize()) + " bytes, too few for " +
                std::to_string(width) + "x" + std::to_string(height);
    return out;
  }
  // The wrapper aliases OpenNI2's buffer, which is reused after release: every
  // path below copies.
  void* data = const_cast<void*>(frame.getData());
  if (is_depth) {
    cv::Mat raw(height, width, CV_16UC1, data, static_cast<size_t>(stride));
    if (format == openni::PIXEL_FORMAT_DEPTH_1_MM) {
      out.image = raw.clone();
    } else if (format == openni::PIXEL_FORMAT_DEPTH_100_UM) {
      raw.convertTo(out.image, CV_16UC1, 0.1);
    } else {
      out.error = where + " has format " + pixel_format_name(format);
      return out;
    }
  } else {
    if (format != openni::PIXEL_FORMAT_RGB888) {
      out.error = where + " has format " + pixel_format_name(format);
      return out;
    }
    cv::Mat raw(height, width, CV_8UC3, data, static_cast<size_t>(stride));
    cv::cvtColor(raw, out.image, cv::COLOR_RGB2BGR);
  }
  if (is_depth ? flip_depth_ : flip_color_) cv::flip(out.image, out.image, 1);
  return out;
}

bool OpenNI2Source::read_one(int timeout_ms) {
  // The file device counts its frames; a stream that has given them all is not
  // waited on, so the end arrives without a timeout.
  const bool color_done = is_file_ && !options_.repeat && frames_total_color_ > 0 &&
                          frames_read_color_ >= frames_total_color_;
  const bool depth_done = is_file_ && !options_.repeat && frames_total_depth_ > 0 &&
                          frames_read_depth_ >= frames_total_depth_;
  openni::VideoStream* streams[2];
  bool is_depth[2];
  int count = 0;
  if (!color_done) {
    streams[count] = &impl_->color;
    is_depth[count++] = false;
  }
  if (!depth_done) {
    streams[count] = &impl_->depth;
    is_depth[count++] = true;
  }
  if (count == 0) return false;
  int ready = -1;
  if (openni::OpenNI::waitForAnyStream(streams, count, &ready, timeout_ms) != openni::STATUS_OK ||
      ready < 0 || ready >= count)
    return false;
  if (streams[ready]->readFrame(&impl_->frame) != openni::STATUS_OK) {
    Pending failed;
    failed.error = std::string(is_depth[ready] ? "depth" : "colour") +
                   " frame could not be read: " + extended_error();
    failed.timestamp_us = last_raw_us_[is_depth[ready] ? kDepth : kColor];
    (is_depth[ready] ? depth_queue_ : color_queue_).push_back(std::move(failed));
  } else {
    Pending pending = convert(is_depth[ready]);
    (is_depth[ready] ? depth_queue_ : color_queue_).push_back(std::move(pending));
  }
  ++(is_depth[ready] ? frames_read_depth_ : frames_read_color_);
  impl_->frame.release();
  return true;
}

int64_t OpenNI2Source::to_stamp_ns(int64_t timestamp_us) {
  if (!first_timestamp_us_) first_timestamp_us_ = timestamp_us;
  int64_t stamp = base_wall_ns_ + (timestamp_us - *first_timestamp_us_) * 1000;
  return stamp;
}

std::optional<SourceItem> OpenNI2Source::try_pair(bool flush) {
  // Frames that could not be converted are reported as soon as they are at the head.
  for (auto* queue : {&color_queue_, &depth_queue_}) {
    if (!queue->empty() && !queue->front().error.empty()) {
      std::string reason = std::move(queue->front().error);
      queue->pop_front();
      return SourceItem::bad(std::move(reason));
    }
  }
  const int64_t window = options_.max_pair_dt_us;
  const auto unpaired = [&](bool depth) {
    Pending& head = depth ? depth_queue_.front() : color_queue_.front();
    const std::string reason = std::string(depth ? "depth" : "colour") + " frame at " +
                               std::to_string(head.timestamp_us) + " us has no " +
                               (depth ? "colour" : "depth") + " frame within " +
                               std::to_string(window / 1000) + " ms";
    ++(depth ? unpaired_depth_ : unpaired_color_);
    (depth ? depth_queue_ : color_queue_).pop_front();
    return SourceItem::bad(reason);
  };
  if (color_queue_.empty() || depth_queue_.empty()) {
    // One stream is ahead. Its head stays until the other stream catches up,
    // unless it cannot (end of file) or has waited too long (a dead stream).
    auto& queue = color_queue_.empty() ? depth_queue_ : color_queue_;
    if (!queue.empty() && (flush || queue.size() > kMaxQueued))
      return unpaired(&queue == &depth_queue_);
    return std::nullopt;
  }
  const Pending& color = color_queue_.front();
  const Pending& depth = depth_queue_.front();
  if (depth.timestamp_us < color.timestamp_us - window) return unpaired(true);
  if (color.timestamp_us < depth.timestamp_us - window) return unpaired(false);
  // Within the window. A later frame of either stream may be nearer still: then
  // the head is the one without a partner (nearest-neighbour pairing).
  const int64_t dt = std::llabs(color.timestamp_us - depth.timestamp_us);
  if (depth_queue_.size() > 1 && depth_queue_[1].error.empty() &&
      std::llabs(depth_queue_[1].timestamp_us - color.timestamp_us) < dt)
    return unpaired(true);
  if (color_queue_.size() > 1 && color_queue_[1].error.empty() &&
      std::llabs(color_queue_[1].timestamp_us - depth.timestamp_us) < dt)
    return unpaired(false);
  // Only the earlier head's stream can hold a nearer partner for the later head
  // (its next frame); without that frame, wait for it unless the file has ended
  // or the heads are within half a period (the next frame is then farther).
  const bool depth_earlier = depth.timestamp_us < color.timestamp_us;
  const size_t earlier_queued = depth_earlier ? depth_queue_.size() : color_queue_.size();
  if (!flush && earlier_queued < 2 && dt * 2 > kFramePeriodUs) return std::nullopt;

  RgbdFrame frame;
  frame.sequence = sequence_++;
  int64_t stamp = to_stamp_ns(color.timestamp_us);
  // Stamps must rise even if a device clock stutters.
  if (frame.sequence > 0 && stamp <= last_stamp_ns_) stamp = last_stamp_ns_ + 1;
  last_stamp_ns_ = stamp;
  frame.stamp_ns = stamp;
  frame.depth_stamp_ns = stamp + (depth.timestamp_us - color.timestamp_us) * 1000;
  frame.color = std::move(color_queue_.front().image);
  frame.depth = std::move(depth_queue_.front().image);
  frame.depth_units_per_metre = camera_.depth_units_per_metre;
  color_queue_.pop_front();
  depth_queue_.pop_front();
  return SourceItem::of(std::move(frame));
}

SourceItem OpenNI2Source::next() {
  if (ended_) return SourceItem::end();
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::milliseconds(options_.read_timeout_ms);
  for (;;) {
    if (auto item = try_pair(false)) return std::move(*item);
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                          deadline - std::chrono::steady_clock::now())
                          .count();
    if (left > 0 && read_one(static_cast<int>(left))) continue;
    if (!is_file_ || options_.repeat) {
      // A live device (or a looping file) that stays silent: report, do not hang.
      return SourceItem::bad("no frame from " + std::string(is_file_ ? "the file" : "the device") +
                             " within " + std::to_string(options_.read_timeout_ms) + " ms");
    }
    // The file has given what it has (or stopped early): drain, then end.
    const bool complete =
        frames_read_color_ >= frames_total_color_ && frames_read_depth_ >= frames_total_depth_;
    if (auto item = try_pair(true)) return std::move(*item);
    if (!complete)
      logger()->warn("recording '{}' stopped after {} of {} colour and {} of {} depth frames",
                     options_.uri, frames_read_color_, frames_total_color_, frames_read_depth_,
                     frames_total_depth_);
    ended_ = true;
    return SourceItem::end();
  }
}

}  // namespace rgbd::agent
