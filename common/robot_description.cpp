#include "common/robot_description.hpp"

#include <cmath>
#include <filesystem>
#include <sstream>

#include <Eigen/SVD>

#include "common/config.hpp"

namespace rgbd {

namespace {

constexpr double kDeg = M_PI / 180.0;

// The mounting as written: rotation rows and translation in metres.
struct MountingFields {
  std::vector<std::vector<double>> rotation;
  std::vector<double> translation_m;
};

struct FrameNames {
  std::string map, base, camera;
};

struct GravityFields {
  bool from_mounting = false;
  double settle_s = 3.0;
  double max_disagreement_deg = 10.0;
};

template <typename Visitor>
void fields(Visitor& v, FrameNames& f) {
  v.field("map", f.map);
  v.field("base", f.base);
  v.field("camera", f.camera);
}

template <typename Visitor>
void fields(Visitor& v, MountingFields& m) {
  v.field("translation_m", m.translation_m);
  v.field("rotation", m.rotation);
}

template <typename Visitor>
void fields(Visitor& v, GravityFields& g) {
  v.field("from_mounting", g.from_mounting);
  v.field("settle_s", g.settle_s);
  v.field("max_disagreement_deg", g.max_disagreement_deg);
}

}  // namespace

Result<Eigen::Matrix3d> checked_rotation(const Eigen::Matrix3d& m) {
  using R = Result<Eigen::Matrix3d>;
  if (!m.allFinite()) return R::failure("not finite");
  const double off = (m.transpose() * m - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  const double det = m.determinant();
  if (off > 1e-4 || det < 0.0) {
    std::ostringstream reason;
    reason << "not a rotation (R^T R differs from I by " << off << ", determinant " << det
           << "; rows must be orthonormal, determinant +1)";
    return R::failure(reason.str());
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  return Eigen::Matrix3d(svd.matrixU() * svd.matrixV().transpose());
}

Result<RobotDescription> RobotDescription::from_yaml(const YAML::Node& root) {
  using R = Result<RobotDescription>;
  RobotDescription d;
  std::vector<std::string> errors;
  ConfigReader reader(root, "", &errors);
  reader.read("name", d.name);
  FrameNames names{d.map_frame, d.base_frame, d.camera_frame};
  read_section(reader, "frames", names);
  MountingFields mounting;
  ConfigReader mounting_reader = read_section(reader, "mounting", mounting);
  GravityFields gravity{d.gravity_from_mounting, d.gravity_settle_s,
                        d.max_gravity_disagreement_deg};
  ConfigReader gravity_reader = read_section(reader, "gravity", gravity);
  reader.reject_unknown_keys();

  reader.require(!d.name.empty(), "name", "non-empty");
  ConfigReader frames_reader = reader.section("frames");
  frames_reader.require(!names.map.empty() && !names.base.empty() && !names.camera.empty(),
                        "map/base/camera", "non-empty names");
  frames_reader.require(
      names.map != names.base && names.map != names.camera && names.base != names.camera,
      "map/base/camera", "three different names");
  d.map_frame = names.map;
  d.base_frame = names.base;
  d.camera_frame = names.camera;

  if (!mounting.translation_m.empty()) {
    const auto& t = mounting.translation_m;
    const bool ok = t.size() == 3 && std::isfinite(t[0]) && std::isfinite(t[1]) &&
                    std::isfinite(t[2]) && std::abs(t[0]) < 100 && std::abs(t[1]) < 100 &&
                    std::abs(t[2]) < 100;
    mounting_reader.require(ok, "translation_m", "three finite numbers (metres, |x| < 100)");
    if (ok) d.T_base_camera.translation() = Eigen::Vector3d(t[0], t[1], t[2]);
  }
  if (!mounting.rotation.empty()) {
    bool shape = mounting.rotation.size() == 3;
    for (const auto& row : mounting.rotation) shape = shape && row.size() == 3;
    mounting_reader.require(shape, "rotation", "three rows of three numbers");
    if (shape) {
      Eigen::Matrix3d m;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) m(r, c) = mounting.rotation[r][c];
      auto rotation = checked_rotation(m);
      if (rotation)
        d.T_base_camera.linear() = *rotation;
      else
        errors.push_back("mounting.rotation: " + rotation.error());
    }
  }

  gravity_reader.require(
      std::isfinite(gravity.settle_s) && gravity.settle_s >= 0.0 && gravity.settle_s <= 60.0,
      "settle_s", "in [0, 60] seconds");
  gravity_reader.require(gravity.max_disagreement_deg > 0.0 && gravity.max_disagreement_deg <= 90.0,
                         "max_disagreement_deg", "in (0, 90]");
  d.gravity_from_mounting = gravity.from_mounting;
  d.gravity_settle_s = gravity.settle_s;
  d.max_gravity_disagreement_deg = gravity.max_disagreement_deg;
  if (auto status = config_status(errors); !status) return R::failure(status.error());
  return d;
}

Result<RobotDescription> RobotDescription::load(const std::string& path) {
  using R = Result<RobotDescription>;
  if (path.empty()) return R::failure("robot description: no file given");
  auto root = load_yaml_file(path);
  if (!root) return R::failure(root.error());
  auto d = from_yaml(*root);
  if (!d) return R::failure("robot description '" + path + "': " + d.error());
  return d;
}

std::string RobotDescription::to_yaml() const {
  YAML::Emitter e;
  e.SetDoublePrecision(9);
  e << YAML::BeginMap;
  e << YAML::Key << "name" << YAML::Value << name;
  FrameNames names{map_frame, base_frame, camera_frame};
  emit_section(e, "frames", names, YAML::Flow);
  MountingFields mounting;
  const Eigen::Vector3d t = T_base_camera.translation();
  mounting.translation_m = {t.x(), t.y(), t.z()};
  for (int r = 0; r < 3; ++r)
    mounting.rotation.push_back(
        {T_base_camera.linear()(r, 0), T_base_camera.linear()(r, 1), T_base_camera.linear()(r, 2)});
  e << YAML::Key << "mounting" << YAML::Value << YAML::BeginMap;
  e << YAML::Key << "translation_m" << YAML::Value << YAML::Flow << mounting.translation_m;
  e << YAML::Key << "rotation" << YAML::Value << YAML::BeginSeq;
  for (const auto& row : mounting.rotation) e << YAML::Flow << row;
  e << YAML::EndSeq << YAML::EndMap;
  GravityFields gravity{gravity_from_mounting, gravity_settle_s, max_gravity_disagreement_deg};
  emit_section(e, "gravity", gravity);
  e << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

Result<std::optional<RobotDescription>> find_robot_description(const std::string& folder) {
  using R = Result<std::optional<RobotDescription>>;
  const std::filesystem::path path = std::filesystem::path(folder) / kRobotDescriptionFile;
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return std::optional<RobotDescription>();
  auto d = RobotDescription::load(path.string());
  if (!d) return R::failure(d.error());
  return std::optional<RobotDescription>(std::move(*d));
}

RobotDescription walking_robot_description(double height_m, double tilt_down_deg) {
  RobotDescription d;
  d.name = "messor2";
  const double s = std::sin(tilt_down_deg * kDeg), c = std::cos(tilt_down_deg * kDeg);
  Eigen::Matrix3d R;
  // Columns: the camera's x (right), y (down) and z (ahead) in the base frame.
  R.col(0) = Eigen::Vector3d(0.0, -1.0, 0.0);
  R.col(1) = Eigen::Vector3d(-s, 0.0, -c);
  R.col(2) = Eigen::Vector3d(c, 0.0, -s);
  d.T_base_camera.linear() = R;
  d.T_base_camera.translation() = Eigen::Vector3d(0.0, 0.0, height_m);
  d.gravity_from_mounting = true;
  return d;
}

}  // namespace rgbd
