#pragma once

#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "common/result.hpp"

namespace rgbd {

// Reads typed fields of one YAML mapping, remembers which keys were used and
// collects errors, so a config loader can reject unknown keys and report every
// bad field at once. Absent keys keep the caller's defaults.
class ConfigReader {
 public:
  ConfigReader(YAML::Node node, std::string path, std::vector<std::string>* errors);

  template <typename T>
  void read(const std::string& key, T& value) {
    used_.insert(key);
    if (!node_ || !node_.IsMap()) return;
    const YAML::Node field = node_[key];
    if (!field) return;
    try {
      value = field.as<T>();
    } catch (const YAML::Exception&) {
      errors_->push_back(where(key) + ": cannot read '" + dump(field) + "' as the expected type");
    }
  }

  // The same as read(); lets one field list serve reading and writing.
  template <typename T>
  void field(const std::string& key, T& value) {
    read(key, value);
  }

  // A nested mapping; absent sections read as all defaults.
  ConfigReader section(const std::string& key);

  // Records a range error for key unless ok holds.
  void require(bool ok, const std::string& key, const std::string& rule);

  // Reports keys in the mapping that nobody read; call after all reads.
  void reject_unknown_keys();

  const std::string& path() const { return path_; }

 private:
  std::string where(const std::string& key) const {
    return path_.empty() ? key : path_ + "." + key;
  }
  static std::string dump(const YAML::Node& n);

  YAML::Node node_;
  std::string path_;
  std::vector<std::string>* errors_;
  std::set<std::string> used_;
};

// Loads a YAML file, or an empty node for an empty path; the reason on failure.
Result<YAML::Node> load_yaml_file(const std::string& path);

// Joins collected config errors into one message, or success if none.
Status config_status(const std::vector<std::string>& errors);

// Config::load for every typed config: reads `path` (empty: the defaults) and
// hands it to Config::from_yaml; errors name the file.
template <typename Config>
Result<Config> load_config_file(const std::string& path) {
  auto root = load_yaml_file(path);
  if (!root) return Result<Config>::failure(root.error());
  auto config = Config::from_yaml(*root);
  if (!config && !path.empty()) return Result<Config>::failure(path + ": " + config.error());
  return config;
}

// The writing side of a config's fields() visitor: each field(key, value)
// becomes a YAML key/value pair, so one field list serves loading
// (ConfigReader) and printing the effective configuration.
class YamlFieldEmitter {
 public:
  explicit YamlFieldEmitter(YAML::Emitter& e) : e_(e) {}
  template <typename T>
  void field(const std::string& key, const T& value) {
    e_ << YAML::Key << key << YAML::Value << value;
  }

 private:
  YAML::Emitter& e_;
};

// One section of a config file, read with the section type's field list: a
// `fields(visitor, section)` found by argument-dependent lookup (declare it in
// the section type's namespace, not in an anonymous one). Unknown keys are
// reported; range checks are the caller's, on the returned reader.
template <typename Section>
ConfigReader read_section(ConfigReader& parent, const std::string& key, Section& section) {
  ConfigReader reader = parent.section(key);
  fields(reader, section);
  reader.reject_unknown_keys();
  return reader;
}

// read_section, then the section's range checks: a `check(reader, section)`
// found by argument-dependent lookup, as `fields`.
template <typename Section>
void load_checked_section(ConfigReader& parent, const std::string& key, Section& section) {
  ConfigReader reader = read_section(parent, key, section);
  check(reader, section);
}

// The writing side of read_section: `key: {fields...}`.
template <typename Section>
void emit_section(YAML::Emitter& e, const std::string& key, Section section,
                  YAML::EMITTER_MANIP style = YAML::Block) {
  e << YAML::Key << key << YAML::Value << style << YAML::BeginMap;
  YamlFieldEmitter emitter(e);
  fields(emitter, section);
  e << YAML::EndMap;
}

}  // namespace rgbd
