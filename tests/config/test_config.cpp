#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "config/config.h"

using dtppo::config::Config;
using dtppo::config::ConfigError;
using dtppo::config::toolkit_schema;

namespace {

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

std::string write_temp(const std::string& name, const std::string& text) {
  auto path = std::filesystem::temp_directory_path() / name;
  std::ofstream(path) << text;
  return path.string();
}

}  // namespace

TEST(Config, DefaultsComeFromTheSchema) {
  Config c(toolkit_schema());
  EXPECT_EQ(c.get_int("sim.physics_hz"), 240);
  EXPECT_DOUBLE_EQ(c.get_double("sim.speed_limit"), 0.25);
  EXPECT_EQ(c.source_of("sim.physics_hz"), "default");
}

TEST(Config, NestedYamlAndOverridesMergeInOrder) {
  Config c(toolkit_schema());
  c.merge_yaml("sim:\n  ctrl_hz: 48\n  speed_limit: 1\nseed: 7\n", "a.yaml");
  c.merge_yaml("sim: {ctrl_hz: 120}\n", "b.yaml");
  c.set("seed=9");
  EXPECT_EQ(c.get_int("sim.ctrl_hz"), 120);
  EXPECT_EQ(c.source_of("sim.ctrl_hz"), "b.yaml");
  EXPECT_DOUBLE_EQ(c.get_double("sim.speed_limit"), 1.0);  // an integer is a valid number
  EXPECT_EQ(c.get_int("seed"), 9);
  EXPECT_EQ(c.source_of("seed"), "--set");
}

TEST(Config, UnknownKeyNamesKeyAndFile) {
  Config c(toolkit_schema());
  const auto msg = error_of([&] { c.merge_yaml("sim:\n  phyiscs_hz: 240\n", "configs/x.yaml"); });
  EXPECT_NE(msg.find("configs/x.yaml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'sim.phyiscs_hz'"), std::string::npos) << msg;
  EXPECT_NE(error_of([&] { c.set("nope=1"); }).find("'nope'"), std::string::npos);
}

TEST(Config, WrongTypeNamesKeyFileAndValue) {
  Config c(toolkit_schema());
  auto msg = error_of([&] { c.merge_yaml("sim: {physics_hz: 240.5}\n", "q.yaml"); });
  EXPECT_NE(msg.find("q.yaml: key 'sim.physics_hz' must be an integer, got '240.5'"), std::string::npos)
      << msg;
  msg = error_of([&] { c.set("sim.speed_limit=fast"); });
  EXPECT_NE(msg.find("--set: key 'sim.speed_limit' must be a number"), std::string::npos) << msg;
  msg = error_of([&] { c.merge_yaml("sim: {map: {train: 3}}\n", "t.yaml"); });
  EXPECT_NE(msg.find("must be a list of strings"), std::string::npos) << msg;
  // A failed merge leaves earlier values untouched.
  EXPECT_EQ(c.get_int("sim.physics_hz"), 240);
}

TEST(Config, BadSyntaxAndMissingFileAreErrors) {
  Config c(toolkit_schema());
  EXPECT_NE(error_of([&] { c.merge_yaml("sim: [1, 2\n", "bad.yaml"); }).find("bad.yaml: invalid YAML"),
            std::string::npos);
  EXPECT_NE(error_of([&] { c.merge_file("/nonexistent/x.yaml"); }).find("cannot open"), std::string::npos);
  EXPECT_NE(error_of([&] { c.set("novalue"); }).find("expected key=value"), std::string::npos);
}

TEST(Config, PrintedConfigLoadsBackToTheSameValues) {
  Config a(toolkit_schema());
  a.set("sim.ctrl_hz=48");
  a.set("sim.map.train=[I-10, II-50]");
  Config b(toolkit_schema());
  b.merge_file(write_temp("dtppo_roundtrip.yaml", a.to_yaml()));
  EXPECT_EQ(a.to_json(), b.to_json());
  EXPECT_EQ(b.get_strings("sim.map.train"), (std::vector<std::string>{"I-10", "II-50"}));
}

TEST(Config, ShippedConfigsAreValid) {
  for (const auto& entry : std::filesystem::recursive_directory_iterator(DTPPO_SOURCE_DIR "/configs")) {
    if (entry.path().extension() != ".yaml") continue;
    Config c(toolkit_schema());
    EXPECT_NO_THROW(c.merge_file(entry.path().string())) << entry.path();
  }
}
