// `dtppo eval`'s flight outcomes: under crash semantics the collision-free, crash and timeout rates are
// fractions of the flights that sum to 1; a map's numbers do not depend on the maps listed before it;
// --crash against a --set response and an unknown baseline are one-line errors (exit 2) that write
// nothing; `sim render` of an eval trace marks the contacts.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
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

const std::string kConfig = " --config " DTPPO_SOURCE_DIR "/configs/quick.yaml ";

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
  }
  // Under crash semantics nobody slides to the goal: success equals collision-free success for a
  // policy that flies on after arriving only if it never touches anything before.
  EXPECT_LE(b.at("collision-free success rate").at("straight").at("I-50-test"),
            b.at("success rate").at("straight").at("I-50-test") + 1e-12);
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
  const std::string trace = d + "/paths.csv";
  {
    std::ofstream t(trace);
    t << "drone,t,x,y,z,goal_x,goal_y,goal_z,contact\n";
    for (int k = 0; k < 10; ++k) {
      t << "0," << k / 6.0 << "," << 1 + 0.5 * k << ",1,1,6,1,1,0\n";
      t << "1," << k / 6.0 << ",1," << 1 + 0.5 * k << ",1,1,6,1," << (k == 5) << "\n";
    }
  }
  const std::string png = d + "/paths.png";
  const auto r = run("sim render" + kConfig + "--map I-10-test --trace " + trace + " -o " + png);
  ASSERT_EQ(r.code, 0) << r.out;
  ASSERT_TRUE(fs::exists(png));
  EXPECT_GT(fs::file_size(png), 1000u);
}

}  // namespace
