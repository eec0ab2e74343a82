#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "common/codecs/codec_types.hpp"
#include "common/result.hpp"

namespace rgbd::agent {

// Where the frames come from, parsed from "--source" / `source:`.
struct SourceSpec {
  enum class Kind {
    kOpenNI2Device,  // "openni2": the first OpenNI2 device found
    kOniFile,        // "oni:FILE": an .oni recording through OpenNI2's file device
    kTumFolder,      // "tum:DIR": a TUM RGB-D folder
    kRecording,      // "recording:FILE": a recording the agent wrote (already encoded)
    kSynthetic,      // "synthetic:SCENE": a synthetic scene (SyntheticSource::scene_names())
  };
  Kind kind = Kind::kSynthetic;
  std::string argument;  // path or scene name; empty for the device

  // Parses a spec; the failure lists the accepted forms. Any thread.
  static Result<SourceSpec> parse(const std::string& text);
  std::string to_string() const;
  // A live camera (frames come at the device's rate and are not replayable).
  bool is_live() const { return kind == Kind::kOpenNI2Device; }
};

// How fast frames go out.
enum class Pace {
  kRecorded,  // at the rate of the stamps (sleep until stamp - first stamp has elapsed)
  kReliable,  // as fast as the consumer acknowledges, at most ack_window frames in flight
  kMax,       // as fast as possible; a reliable writer blocks when the reader's history is full
};

// The rgbd/frames QoS.
enum class QosChoice {
  kAuto,    // live for an OpenNI2 device (unless pace is reliable), replay otherwise
  kLive,    // best-effort keep-last: a late frame is worth less than the next one
  kReplay,  // reliable KEEP_ALL: nothing lost, the writer waits for the reader
};

const char* to_string(Pace pace);
const char* to_string(QosChoice qos);
Result<Pace> parse_pace(const std::string& name);
Result<QosChoice> parse_qos(const std::string& name);

// Every setting of the sensor agent. The defaults are the built-in
// configuration; deploy/config/sensor_agent.yaml lists them (a test keeps the
// two equal). Strings hold the YAML spelling so that the struct round-trips.
struct AgentConfig {
  std::string source = "synthetic:desk";  // see SourceSpec
  // Intrinsics: "auto" (the source's own: FOV of the OpenNI2 stream, the TUM
  // folder's freiburgN preset, the synthetic camera), a preset name or a YAML
  // camera file. A recording carries its intrinsics in every frame.
  std::string camera = "auto";
  std::string camera_id;  // "" = derived from the source ("tum:rgbd_dataset_freiburg1_xyz", ...)
  std::string depth_codec = "zstd";  // png16 | zstd | rvl (lossless)
  int jpeg_quality = 90;             // colour JPEG quality, 1..100
  std::string pace = "recorded";     // recorded | reliable | max
  std::string qos = "auto";          // auto | live | replay
  int ack_window = 4;                // reliable pace: frames sent but not yet acknowledged
  double ack_timeout_s = 10.0;       // reliable pace: give up when no ack progress this long
  // Replay QoS: wait this long for a frame subscriber before the first frame; 0 = do not wait.
  double match_timeout_s = 30.0;
  // End of a replay: wait this long for the readers to acknowledge every frame.
  double finish_timeout_s = 30.0;
  double status_period_s = 1.0;    // agent/status period
  double progress_period_s = 2.0;  // progress log line period
  uint64_t max_frames = 0;         // stop after this many frames sent; 0 = until the source ends
  // Skip the source's first n frames (resume a replay after a restart); their
  // sequence numbers stay used, so the first frame sent has seq n.
  uint64_t start_frame = 0;
  bool loop = false;   // start the source again at its end (not for a device)
  std::string record;  // write what is sent to this recording file; "" = off
  // The robot description sent with every frame (deploy/config/robots/*.yaml);
  // "" = the source's own (a TUM folder's robot.yaml, a synthetic walking
  // scene's mounting), else none.
  std::string robot;

  struct Dds {
    std::string xml;  // "" = the repository's deploy/dds/one_host.xml
    std::string profile = "rgbd_one_host";
    uint32_t domain = 0;
  } dds;

  struct Synthetic {
    uint64_t frames = 300;
    uint64_t seed = 1;
    double noise = 0.0;  // depth noise sigma at 1 m (metres), grows with z^2
    double blur = 0.0;   // motion blur length (pixels)
  } synthetic;

  struct OpenNI2 {
    int read_timeout_ms = 1000;  // longest wait for one frame
  } openni2;

  // Reads a YAML file (empty path: defaults), validates and rejects unknown
  // keys; every problem is listed in the error.
  static Result<AgentConfig> load(const std::string& path);
  static Result<AgentConfig> from_yaml(const YAML::Node& root);
  // Validation alone, for a config changed after loading (command-line overrides).
  Status validate() const;
  // The configuration as YAML (the same keys load() reads).
  std::string to_yaml() const;

  // Typed views of validated fields (call after validate()).
  SourceSpec source_spec() const;
  codec::DepthCodec depth_codec_value() const;
  Pace pace_value() const;
  // `qos` with auto resolved for this source and pace.
  QosChoice effective_qos() const;
  // dds.xml, or the repository's one-host profile when empty.
  std::string dds_xml_path() const;
};

// The repository's deploy/dds/one_host.xml (set at build time).
std::string default_dds_xml();

}  // namespace rgbd::agent
