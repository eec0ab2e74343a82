#include "sensor_agent/agent_config.hpp"

#include <cmath>
#include <utility>

#include "common/camera.hpp"
#include "common/config.hpp"
#include "common/sim/synthetic_source.hpp"

#ifndef RGBD_AGENT_DEFAULT_DDS_XML
#error "RGBD_AGENT_DEFAULT_DDS_XML must name deploy/dds/one_host.xml (set by CMake)"
#endif

namespace rgbd::agent {

// The sections' field lists, in this namespace (not an anonymous one) so
// that read_section and emit_section find them.
template <typename Visitor>
static void fields(Visitor& v, AgentConfig::Dds& c) {
  v.field("xml", c.xml);
  v.field("profile", c.profile);
  v.field("domain", c.domain);
}

template <typename Visitor>
static void fields(Visitor& v, AgentConfig::Synthetic& c) {
  v.field("frames", c.frames);
  v.field("seed", c.seed);
  v.field("noise", c.noise);
  v.field("blur", c.blur);
}

template <typename Visitor>
static void fields(Visitor& v, AgentConfig::OpenNI2& c) {
  v.field("read_timeout_ms", c.read_timeout_ms);
}

namespace {

constexpr const char* kSourceForms =
    "openni2 | oni:FILE | tum:DIR | recording:FILE | synthetic:SCENE";

bool starts_with(const std::string& text, const std::string& prefix) {
  return text.compare(0, prefix.size(), prefix) == 0;
}

// One field list serves reading (ConfigReader) and writing (YamlFieldEmitter),
// so the shipped file, the loader and to_yaml() cannot disagree on a key.
template <typename Visitor>
void top_fields(Visitor& v, AgentConfig& c) {
  v.field("source", c.source);
  v.field("camera", c.camera);
  v.field("camera_id", c.camera_id);
  v.field("depth_codec", c.depth_codec);
  v.field("jpeg_quality", c.jpeg_quality);
  v.field("pace", c.pace);
  v.field("qos", c.qos);
  v.field("ack_window", c.ack_window);
  v.field("ack_timeout_s", c.ack_timeout_s);
  v.field("match_timeout_s", c.match_timeout_s);
  v.field("finish_timeout_s", c.finish_timeout_s);
  v.field("status_period_s", c.status_period_s);
  v.field("progress_period_s", c.progress_period_s);
  v.field("max_frames", c.max_frames);
  v.field("start_frame", c.start_frame);
  v.field("loop", c.loop);
  v.field("record", c.record);
  v.field("robot", c.robot);
}

// Collects range errors under the same "section.key: must be ..." wording
// ConfigReader uses, for validate() on a struct that did not come from YAML.
class Checker {
 public:
  Checker(std::string path, std::vector<std::string>* errors)
      : path_(std::move(path)), errors_(errors) {}
  void require(bool ok, const std::string& key, const std::string& rule) {
    if (!ok) errors_->push_back(where(key) + ": must be " + rule);
  }
  void fail(const std::string& key, const std::string& message) {
    errors_->push_back(where(key) + ": " + message);
  }
  Checker section(const std::string& key) const { return Checker(where(key), errors_); }

 private:
  std::string where(const std::string& key) const {
    return path_.empty() ? key : path_ + "." + key;
  }
  std::string path_;
  std::vector<std::string>* errors_;
};

bool finite_in(double v, double lo, double hi) {
  return std::isfinite(v) && v >= lo && v <= hi;
}

void check(Checker& r, const AgentConfig& c) {
  auto spec = SourceSpec::parse(c.source);
  if (!spec) r.fail("source", spec.error());
  if (c.camera.empty()) {
    r.require(false, "camera", "auto, a preset name or a YAML camera file");
  } else if (c.camera != "auto") {
    if (auto camera = load_camera(c.camera); !camera) r.fail("camera", camera.error());
  }
  if (auto codec = codec::parse_depth_codec(c.depth_codec); !codec)
    r.fail("depth_codec", codec.error());
  r.require(c.jpeg_quality >= 1 && c.jpeg_quality <= 100, "jpeg_quality", "in [1, 100]");
  auto pace = parse_pace(c.pace);
  if (!pace) r.fail("pace", pace.error());
  auto qos = parse_qos(c.qos);
  if (!qos) r.fail("qos", qos.error());
  if (pace && qos && *pace == Pace::kReliable && *qos == QosChoice::kLive)
    r.fail("qos", "live (best-effort) cannot carry pace 'reliable': use replay or auto");
  r.require(c.ack_window >= 1 && c.ack_window <= 1000, "ack_window", "in [1, 1000]");
  r.require(finite_in(c.ack_timeout_s, 0.1, 3600.0), "ack_timeout_s", "in [0.1, 3600]");
  r.require(finite_in(c.match_timeout_s, 0.0, 3600.0), "match_timeout_s",
            "in [0, 3600] (0 = do not wait)");
  r.require(finite_in(c.finish_timeout_s, 0.0, 3600.0), "finish_timeout_s", "in [0, 3600]");
  r.require(finite_in(c.status_period_s, 0.05, 3600.0), "status_period_s", "in [0.05, 3600]");
  r.require(finite_in(c.progress_period_s, 0.1, 3600.0), "progress_period_s", "in [0.1, 3600]");
  if (spec && spec->is_live() && c.loop) r.fail("loop", "a live device cannot loop");

  Checker dds = r.section("dds");
  dds.require(!c.dds.profile.empty(), "profile", "a participant profile name of the XML file");
  // Fast DDS maps domain ids onto UDP ports; 232 is the largest that fits.
  dds.require(c.dds.domain <= 232, "domain", "in [0, 232]");

  Checker syn = r.section("synthetic");
  syn.require(c.synthetic.frames >= 1 && c.synthetic.frames <= 1'000'000, "frames",
              "in [1, 1000000]");
  syn.require(finite_in(c.synthetic.noise, 0.0, 0.05), "noise", "in [0, 0.05] (metres at 1 m)");
  syn.require(finite_in(c.synthetic.blur, 0.0, 64.0), "blur", "in [0, 64] (pixels)");

  Checker oni = r.section("openni2");
  oni.require(c.openni2.read_timeout_ms >= 1 && c.openni2.read_timeout_ms <= 600'000,
              "read_timeout_ms", "in [1, 600000]");
}

}  // namespace

Result<SourceSpec> SourceSpec::parse(const std::string& text) {
  using R = Result<SourceSpec>;
  SourceSpec spec;
  const auto with_argument = [&](SourceSpec::Kind kind, const std::string& prefix,
                                 const char* what) -> R {
    spec.kind = kind;
    spec.argument = text.substr(prefix.size());
    if (spec.argument.empty())
      return R::failure("source '" + text + "': " + prefix + " needs " + what);
    return spec;
  };
  if (text == "openni2") {
    spec.kind = Kind::kOpenNI2Device;
    return spec;
  }
  if (starts_with(text, "oni:")) return with_argument(Kind::kOniFile, "oni:", "an .oni file");
  if (starts_with(text, "tum:")) return with_argument(Kind::kTumFolder, "tum:", "a folder");
  if (starts_with(text, "recording:"))
    return with_argument(Kind::kRecording, "recording:", "a recording file");
  if (starts_with(text, "synthetic:")) {
    R parsed = with_argument(Kind::kSynthetic, "synthetic:", "a scene name");
    if (!parsed) return parsed;
    std::string names;
    for (const auto& name : SyntheticSource::scene_names()) {
      if (name == parsed->argument) return parsed;
      names += (names.empty() ? "" : ", ") + name;
    }
    return R::failure("source '" + text + "': unknown synthetic scene (known: " + names + ")");
  }
  return R::failure("source '" + text + "' is not one of " + kSourceForms);
}

std::string SourceSpec::to_string() const {
  switch (kind) {
    case Kind::kOpenNI2Device:
      return "openni2";
    case Kind::kOniFile:
      return "oni:" + argument;
    case Kind::kTumFolder:
      return "tum:" + argument;
    case Kind::kRecording:
      return "recording:" + argument;
    case Kind::kSynthetic:
      return "synthetic:" + argument;
  }
  return argument;
}

const char* to_string(Pace pace) {
  switch (pace) {
    case Pace::kRecorded:
      return "recorded";
    case Pace::kReliable:
      return "reliable";
    case Pace::kMax:
      return "max";
  }
  return "?";
}

const char* to_string(QosChoice qos) {
  switch (qos) {
    case QosChoice::kAuto:
      return "auto";
    case QosChoice::kLive:
      return "live";
    case QosChoice::kReplay:
      return "replay";
  }
  return "?";
}

Result<Pace> parse_pace(const std::string& name) {
  for (Pace p : {Pace::kRecorded, Pace::kReliable, Pace::kMax})
    if (name == to_string(p)) return p;
  return Result<Pace>::failure("unknown pace '" + name + "' (recorded, reliable or max)");
}

Result<QosChoice> parse_qos(const std::string& name) {
  for (QosChoice q : {QosChoice::kAuto, QosChoice::kLive, QosChoice::kReplay})
    if (name == to_string(q)) return q;
  return Result<QosChoice>::failure("unknown qos '" + name + "' (auto, live or replay)");
}

Result<AgentConfig> AgentConfig::from_yaml(const YAML::Node& root) {
  std::vector<std::string> errors;
  AgentConfig config;
  ConfigReader r(root, "", &errors);
  top_fields(r, config);
  read_section(r, "dds", config.dds);
  read_section(r, "synthetic", config.synthetic);
  read_section(r, "openni2", config.openni2);
  r.reject_unknown_keys();
  // Values that failed to parse are already listed; range checks would only
  // repeat them with the defaults' values, so they run on a clean read only.
  if (errors.empty()) {
    Checker checker("", &errors);
    check(checker, config);
  }
  if (Status s = config_status(errors); !s) return Result<AgentConfig>::failure(s.error());
  return config;
}

Result<AgentConfig> AgentConfig::load(const std::string& path) {
  return load_config_file<AgentConfig>(path);
}

Status AgentConfig::validate() const {
  std::vector<std::string> errors;
  Checker checker("", &errors);
  check(checker, *this);
  return config_status(errors);
}

std::string AgentConfig::to_yaml() const {
  YAML::Emitter e;
  e << YAML::BeginMap;
  YamlFieldEmitter emitter(e);
  AgentConfig copy = *this;
  top_fields(emitter, copy);
  emit_section(e, "dds", dds);
  emit_section(e, "synthetic", synthetic);
  emit_section(e, "openni2", openni2);
  e << YAML::EndMap;
  return e.c_str();
}

SourceSpec AgentConfig::source_spec() const {
  auto spec = SourceSpec::parse(source);
  return spec ? *spec : SourceSpec{};
}

codec::DepthCodec AgentConfig::depth_codec_value() const {
  auto codec = codec::parse_depth_codec(depth_codec);
  return codec ? *codec : codec::DepthCodec::kZstd;
}

Pace AgentConfig::pace_value() const {
  auto p = parse_pace(pace);
  return p ? *p : Pace::kRecorded;
}

QosChoice AgentConfig::effective_qos() const {
  auto q = parse_qos(qos);
  const QosChoice choice = q ? *q : QosChoice::kAuto;
  if (choice != QosChoice::kAuto) return choice;
  // Reliable pacing counts on every frame arriving, so it always replays.
  if (pace_value() == Pace::kReliable) return QosChoice::kReplay;
  return source_spec().is_live() ? QosChoice::kLive : QosChoice::kReplay;
}

std::string AgentConfig::dds_xml_path() const {
  return dds.xml.empty() ? default_dds_xml() : dds.xml;
}

std::string default_dds_xml() {
  return RGBD_AGENT_DEFAULT_DDS_XML;
}

}  // namespace rgbd::agent
