#include "common/config.hpp"

#include <fstream>

namespace rgbd {

ConfigReader::ConfigReader(YAML::Node node, std::string path, std::vector<std::string>* errors)
    : node_(std::move(node)), path_(std::move(path)), errors_(errors) {
  if (node_ && !node_.IsNull() && !node_.IsMap())
    errors_->push_back((path_.empty() ? std::string("config") : path_) + ": expected a mapping");
}

ConfigReader ConfigReader::section(const std::string& key) {
  used_.insert(key);
  YAML::Node child;
  if (node_ && node_.IsMap() && node_[key]) child = node_[key];
  return ConfigReader(child, where(key), errors_);
}

void ConfigReader::require(bool ok, const std::string& key, const std::string& rule) {
  if (!ok) errors_->push_back(where(key) + ": must be " + rule);
}

void ConfigReader::reject_unknown_keys() {
  if (!node_ || !node_.IsMap()) return;
  for (const auto& kv : node_) {
    // YAML allows any node as a key ("? [a, b]: 1"); as<std::string>() threw
    // on those and the exception left every config loader (found by
    // fuzz_config). Such a key is never a field name.
    if (!kv.first.IsScalar()) {
      errors_->push_back(where(dump(kv.first)) + ": unknown key (not a name)");
      continue;
    }
    const std::string key = kv.first.Scalar();
    if (!used_.count(key)) errors_->push_back(where(key) + ": unknown key");
  }
}

std::string ConfigReader::dump(const YAML::Node& n) {
  YAML::Emitter e;
  e << YAML::Flow << n;
  return e.c_str();
}

Result<YAML::Node> load_yaml_file(const std::string& path) {
  if (path.empty()) return YAML::Node();
  std::ifstream probe(path);
  if (!probe) return Result<YAML::Node>::failure("cannot open config '" + path + "'");
  try {
    return YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    return Result<YAML::Node>::failure("config '" + path + "': " + e.what());
  }
}

Status config_status(const std::vector<std::string>& errors) {
  if (errors.empty()) return Status::success();
  std::string message = "invalid configuration:";
  for (const auto& e : errors) message += "\n  " + e;
  return Status::failure(message);
}

}  // namespace rgbd
