#include "config.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <set>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

namespace dtppo::config {
namespace {

const char* type_name(Type t) {
  switch (t) {
    case Type::Int: return "an integer";
    case Type::Double: return "a number";
    case Type::Bool: return "true or false";
    case Type::String: return "a string";
    case Type::DoubleList: return "a list of numbers";
    case Type::StringList: return "a list of strings";
  }
  return "?";
}

std::string describe(const YAML::Node& n) {
  if (n.IsScalar()) return "'" + n.Scalar() + "'";
  if (n.IsSequence()) return "a list";
  if (n.IsMap()) return "a map";
  return "nothing";
}

template <class T>
bool scalar_as(const YAML::Node& n, T& out) {
  if (!n.IsScalar()) return false;
  try {
    out = n.as<T>();
    return true;
  } catch (const YAML::Exception&) {
    return false;
  }
}

// Converts a YAML node to a value of the schema's type, or throws naming key and source.
Value convert(const KeyDef& def, const YAML::Node& n, const std::string& source) {
  auto fail = [&]() -> ConfigError {
    return ConfigError(source + ": key '" + def.key + "' must be " + type_name(def.type) + ", got " +
                       describe(n));
  };
  switch (def.type) {
    case Type::Int: {
      std::int64_t v = 0;
      if (!scalar_as(n, v)) throw fail();
      return v;
    }
    case Type::Double: {
      double v = 0;
      if (!scalar_as(n, v) || !std::isfinite(v)) throw fail();
      return v;
    }
    case Type::Bool: {
      bool v = false;
      if (!scalar_as(n, v)) throw fail();
      return v;
    }
    case Type::String: {
      if (!n.IsScalar()) throw fail();
      return n.Scalar();
    }
    case Type::DoubleList: {
      if (!n.IsSequence()) throw fail();
      std::vector<double> v;
      for (const auto& e : n) {
        double x = 0;
        if (!scalar_as(e, x) || !std::isfinite(x)) throw fail();
        v.push_back(x);
      }
      return v;
    }
    case Type::StringList: {
      if (!n.IsSequence()) throw fail();
      std::vector<std::string> v;
      for (const auto& e : n) {
        if (!e.IsScalar()) throw fail();
        v.push_back(e.Scalar());
      }
      return v;
    }
  }
  throw fail();
}

YAML::Node to_node(const Value& v) {
  YAML::Node n;
  std::visit(
      [&](const auto& x) {
        using X = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<X, std::vector<double>> || std::is_same_v<X, std::vector<std::string>>) {
          n = YAML::Node(YAML::NodeType::Sequence);
          for (const auto& e : x) n.push_back(e);
        } else {
          n = x;
        }
      },
      v);
  return n;
}

}  // namespace

void Schema::add(std::string key, Type type, Value default_value, std::string doc) {
  KeyDef def{key, type, std::move(default_value), std::move(doc)};
  keys_[std::move(key)] = std::move(def);
}

const KeyDef* Schema::find(const std::string& key) const {
  auto it = keys_.find(key);
  return it == keys_.end() ? nullptr : &it->second;
}

Config::Config(Schema schema) : schema_(std::move(schema)) {
  for (const auto& [key, def] : schema_.keys()) {
    values_[key] = def.default_value;
    sources_[key] = "default";
  }
}

void Config::merge_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw ConfigError(path + ": is a directory, not a config file");
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot open config file");
  std::stringstream ss;
  ss << in.rdbuf();
  merge_yaml(ss.str(), path);
}

void Config::merge_yaml(const std::string& text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(source + ": invalid YAML: " + e.what());
  }
  if (root.IsNull()) return;
  if (!root.IsMap()) throw ConfigError(source + ": a config file must be a map of keys");

  // Walk nested maps; a map below a leaf key, or a leaf nobody declared, is an error. So is a key given
  // twice in one source (yaml-cpp keeps both; `a: {b: 1}` and `a.b: 2` are the same key too).
  std::set<std::string> seen;
  auto walk = [&](auto&& self, const YAML::Node& node, const std::string& prefix) -> void {
    for (const auto& kv : node) {
      if (!kv.first.IsScalar()) throw ConfigError(source + ": a key under '" + prefix + "' is not a name");
      const std::string key = prefix.empty() ? kv.first.Scalar() : prefix + "." + kv.first.Scalar();
      if (!seen.insert(key).second) throw ConfigError(source + ": duplicate key '" + key + "'");
      const KeyDef* def = schema_.find(key);
      if (def == nullptr && kv.second.IsMap()) {
        self(self, kv.second, key);
        continue;
      }
      if (def == nullptr) throw ConfigError(source + ": unknown key '" + key + "'");
      values_[key] = convert(*def, kv.second, source);
      sources_[key] = source;
    }
  };
  walk(walk, root, "");
}

void Config::set(const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw ConfigError("--set: expected key=value, got '" + assignment + "'");
  const std::string key = assignment.substr(0, eq);
  const std::string text = assignment.substr(eq + 1);
  const KeyDef* def = schema_.find(key);
  if (def == nullptr) throw ConfigError("--set: unknown key '" + key + "'");
  YAML::Node node;
  if (def->type == Type::String) {
    node = YAML::Node(text);
  } else {
    try {
      node = YAML::Load(text);
    } catch (const YAML::Exception&) {
      node = YAML::Node(text);
    }
  }
  values_[key] = convert(*def, node, "--set");
  sources_[key] = "--set";
}

const Value& Config::get(const std::string& key, Type type) const {
  const KeyDef* def = schema_.find(key);
  // Asking for an undeclared key or with the wrong type is a programming error.
  if (def == nullptr) throw std::logic_error("config: key '" + key + "' is not in the schema");
  if (def->type != type) throw std::logic_error("config: key '" + key + "' read with the wrong type");
  return values_.at(key);
}

std::int64_t Config::get_int(const std::string& key) const {
  return std::get<std::int64_t>(get(key, Type::Int));
}
double Config::get_double(const std::string& key) const {
  return std::get<double>(get(key, Type::Double));
}
bool Config::get_bool(const std::string& key) const {
  return std::get<bool>(get(key, Type::Bool));
}
const std::string& Config::get_string(const std::string& key) const {
  return std::get<std::string>(get(key, Type::String));
}
const std::vector<double>& Config::get_doubles(const std::string& key) const {
  return std::get<std::vector<double>>(get(key, Type::DoubleList));
}
const std::vector<std::string>& Config::get_strings(const std::string& key) const {
  return std::get<std::vector<std::string>>(get(key, Type::StringList));
}

const std::string& Config::source_of(const std::string& key) const {
  return sources_.at(key);
}

std::string Config::to_yaml() const {
  YAML::Node root(YAML::NodeType::Map);
  for (const auto& [key, value] : values_) {
    // Descend along the dotted path, creating maps as needed.
    std::vector<std::string> parts;
    std::string::size_type start = 0, dot;
    while ((dot = key.find('.', start)) != std::string::npos) {
      parts.push_back(key.substr(start, dot - start));
      start = dot + 1;
    }
    YAML::Node node = root;
    for (const auto& p : parts) {
      if (!node[p]) node[p] = YAML::Node(YAML::NodeType::Map);
      node.reset(node[p]);
    }
    node[key.substr(start)] = to_node(value);
  }
  YAML::Emitter out;
  out.SetDoublePrecision(17);
  out << root;
  return std::string(out.c_str()) + "\n";
}

std::string Config::to_json() const {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [key, value] : values_) {
    std::visit([&](const auto& x) { j[key] = x; }, value);
  }
  return j.dump();
}

}  // namespace dtppo::config
