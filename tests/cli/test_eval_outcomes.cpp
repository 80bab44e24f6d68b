// `dtppo eval`'s flight outcomes: under crash semantics the collision-free, crash and timeout rates are
// fractions of the flights that sum to 1; a map's numbers do not depend on the maps listed before it;
// --crash against a --set response and an unknown baseline are one-line errors (exit 2) that write
// nothing; `sim render` of an eval trace marks the contacts.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "../support/run_dtppo.h"

namespace fs = std::filesystem;
using dtppo_test::lines;
using dtppo_test::run;

namespace {

// metric -> method -> map -> value, from an eval CSV.
using Table = std::map<std::string, std::map<std::string, std::map<std::string, double>>>;
Table read_table(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> maps;
  {
    std::stringstream h(line);
    std::string cell;
    std::getline(h, cell, ',');
    std::getline(h, cell, ',');
    while (std::getline(h, cell, ',')) maps.push_back(cell);
  }
  Table t;
  while (std::getline(in, line)) {
    std::stringstream r(line);
    std::string metric, method, cell;
    std::getline(r, metric, ',');
    std::getline(r, method, ',');
    for (std::size_t k = 0; std::getline(r, cell, ',') && k < maps.size(); ++k)
      t[metric][method][maps[k] + (t[metric][method].count(maps[k]) ? "#2" : "")] = std::stod(cell);
  }
  return t;
}

std::string dir() {
  const fs::path d = fs::temp_directory_path() / ("dtppo_eval_outcomes_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d.string();
}

// quick's flight without the range shield: these tests are about what blind flights hit.
const std::string kConfig =
    " --config " DTPPO_SOURCE_DIR "/configs/quick.yaml --set sim.shield.enabled=false ";

TEST(EvalOutcomes, RatesSumToOneAndAMapIsItsOwnQuestion) {
  const std::string d = dir();
  const auto one = run("eval" + kConfig + "--crash --baseline straight --maps I-10-test --episodes 3 --csv " +
                       d + "/one.csv");
  ASSERT_EQ(one.code, 0) << one.out;
  const auto three =
      run("eval" + kConfig +
          "--crash --baseline straight --maps I-50-test,I-10-test,I-10-test --episodes 3 --csv " + d +
          "/three.csv");
  ASSERT_EQ(three.code, 0) << three.out;
  const Table a = read_table(d + "/one.csv"), b = read_table(d + "/three.csv");
  for (const auto& [metric, methods] : a) {
    const double v = methods.at("straight").at("I-10-test");
    EXPECT_EQ(v, b.at(metric).at("straight").at("I-10-test")) << metric;    // after another map
    EXPECT_EQ(v, b.at(metric).at("straight").at("I-10-test#2")) << metric;  // listed twice
  }
  for (const char* map : {"I-10-test", "I-50-test"}) {
    const double cf = b.at("collision-free success rate").at("straight").at(map),
                 crash = b.at("crash rate").at("straight").at(map),
                 timeout = b.at("timeout rate").at("straight").at(map);
    EXPECT_NEAR(cf + crash + timeout, 1.0, 1e-9) << map;
    EXPECT_GT(crash, 0.5) << map << ": blind straight flight through pillars must mostly crash";
    const double with_drone = b.at("crash rate (drone-drone)").at("straight").at(map);
    EXPECT_LT(with_drone, crash) << map << ": blind flights through pillars hit pillars";
  }
  // Behind the range shield (quick's default) the same blind flights through I-50's pillars crash less.
  const auto shielded =
      run("eval --config " DTPPO_SOURCE_DIR
          "/configs/quick.yaml --crash --baseline straight --maps I-50-test --episodes 3 --csv " +
          d + "/shield.csv");
  ASSERT_EQ(shielded.code, 0) << shielded.out;
  EXPECT_LT(read_table(d + "/shield.csv").at("crash rate").at("straight").at("I-50-test"),
            b.at("crash rate").at("straight").at("I-50-test"));
  // Under `bounce` the same blind flights slide along pillars to their goals: success counts them,
  // collision-free success does not (the reason the outcomes lead the table).
  const auto slide =
      run("eval" + kConfig +
          "--set sim.collision.response=bounce --baseline straight --maps I-10-test --episodes 3 --csv " + d +
          "/bounce.csv");
  ASSERT_EQ(slide.code, 0) << slide.out;
  const Table c = read_table(d + "/bounce.csv");  // measured: success 0.83, collision-free 0.08
  EXPECT_GT(c.at("success rate").at("straight").at("I-10-test"),
            c.at("collision-free success rate").at("straight").at("I-10-test") + 0.3);
}

TEST(EvalOutcomes, BadRequestsAreOneLineAndWriteNothing) {
  const std::string d = dir();
  const std::string csv = d + "/never.csv";
  fs::remove(csv);
  const auto conflict =
      run("eval" + kConfig +
          "--crash --set sim.collision.response=bounce --baseline straight --maps I-10-test "
          "--csv " +
          csv);
  EXPECT_EQ(conflict.code, 2) << conflict.out;
  EXPECT_EQ(lines(conflict.out), 1) << conflict.out;
  EXPECT_NE(conflict.out.find("--crash conflicts with --set sim.collision.response=bounce"),
            std::string::npos)
      << conflict.out;
  const auto unknown = run("eval" + kConfig + "--baseline straight,teleport --maps I-10-test --csv " + csv);
  EXPECT_EQ(unknown.code, 2) << unknown.out;
  EXPECT_EQ(lines(unknown.out), 1) << unknown.out;
  EXPECT_NE(unknown.out.find("'teleport'"), std::string::npos) << unknown.out;
  EXPECT_FALSE(fs::exists(csv));
}

TEST(EvalOutcomes, RenderMarksTheContactsOfATrace) {
  const std::string d = dir();
  // A trace needs a method: the straight baseline has none, so write one by hand in eval's format, with
  // one contact on drone 1.
  // Two traces in eval's format that differ only in one contact on drone 1: the crosses must show.
  auto write_trace = [&](const std::string& path, bool contact) {
    std::ofstream t(path);
    t << "drone,t,x,y,z,goal_x,goal_y,goal_z,contact\n";
    for (int k = 0; k < 10; ++k) {
      t << "0," << k / 6.0 << "," << 1 + 0.5 * k << ",1,1,6,1,1,0\n";
      t << "1," << k / 6.0 << ",1," << 1 + 0.5 * k << ",1,1,6,1," << (contact && k == 5) << "\n";
    }
  };
  write_trace(d + "/with.csv", true);
  write_trace(d + "/without.csv", false);
  for (const char* name : {"with", "without"}) {
    const auto r = run("sim render" + kConfig + "--map I-10-test --trace " + d + "/" + name + ".csv -o " + d +
                       "/" + name + ".png");
    ASSERT_EQ(r.code, 0) << r.out;
  }
  auto slurp = [](const std::string& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  const std::string with = slurp(d + "/with.png"), without = slurp(d + "/without.png");
  EXPECT_GT(with.size(), 1000u);
  EXPECT_NE(with, without) << "a contact must be drawn";
}

}  // namespace
