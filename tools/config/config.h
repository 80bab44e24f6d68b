// Typed configuration: a schema of dotted keys with defaults, merged from YAML
// files and `--set key=value` overrides. Stage libraries never see YAML: the
// CLI reads a Config and fills each stage's plain definition struct from it.
#pragma once

#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

namespace dtppo::config {

enum class Type { Int, Double, Bool, String, DoubleList, StringList };

using Value =
    std::variant<std::int64_t, double, bool, std::string, std::vector<double>, std::vector<std::string>>;

// A bad config file or override: the message names the key and the source.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct KeyDef {
  std::string key;  // dotted path, e.g. "sim.physics_hz"
  Type type;
  Value default_value;
  std::string doc;
};

class Schema {
 public:
  void add(std::string key, Type type, Value default_value, std::string doc);
  const KeyDef* find(const std::string& key) const;
  const std::map<std::string, KeyDef>& keys() const { return keys_; }

 private:
  std::map<std::string, KeyDef> keys_;
};

// The schema of every key the toolkit knows. Each stage adds its keys in its
// own schema_<stage>.cpp.
Schema toolkit_schema();

class Config {
 public:
  explicit Config(Schema schema);

  // Merge a YAML file (nested maps become dotted keys). Later files win.
  void merge_file(const std::string& path);
  // Merge YAML text; `source` names it in error messages.
  void merge_yaml(const std::string& text, const std::string& source);
  // Apply one "key=value" override (the value is parsed as YAML scalar/list).
  void set(const std::string& assignment);

  std::int64_t get_int(const std::string& key) const;
  double get_double(const std::string& key) const;
  bool get_bool(const std::string& key) const;
  const std::string& get_string(const std::string& key) const;
  const std::vector<double>& get_doubles(const std::string& key) const;
  const std::vector<std::string>& get_strings(const std::string& key) const;

  // Where a key's value came from: "default", a file path, or "--set".
  const std::string& source_of(const std::string& key) const;

  // The fully resolved config as nested YAML / as compact JSON (for checkpoints).
  std::string to_yaml() const;
  std::string to_json() const;

  const Schema& schema() const { return schema_; }

 private:
  const Value& get(const std::string& key, Type type) const;

  Schema schema_;
  std::map<std::string, Value> values_;
  std::map<std::string, std::string> sources_;
};

}  // namespace dtppo::config
