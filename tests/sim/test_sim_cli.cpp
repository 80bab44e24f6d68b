// `dtppo sim` end to end: trace reproduces the golden CSVs through the CLI; run
// and render work; bad input is one line and exit 2.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include "../support/run_dtppo.h"
#include "golden_data.h"

namespace {

using dtppo_test::lines;
using dtppo_test::run;

std::string tmp(const std::string& name) {
  return ::testing::TempDir() + "dtppo_sim_cli_" + name;
}

TEST(simCli, TraceReproducesEveryGoldenFile) {
  for (const char* name :
       {"golden_c240_hover.csv", "golden_c240_forward.csv", "golden_hover.csv", "golden_forward.csv"}) {
    const bool c240 = name[7] == 'c';
    const std::string golden = std::string(DTPPO_DATA_DIR) + "/gpd/" + name, out = tmp(name);
    const auto r =
        run("sim trace --actions " + golden + " --ctrl-hz " + (c240 ? "240" : "48") + " -o " + out);
    ASSERT_EQ(r.code, 0) << r.out;
    const auto g = dtppo::sim::testing::load_golden(name);
    std::ifstream in(out);
    std::string header;
    std::getline(in, header);
    std::ifstream gin(golden);
    std::string gheader;
    std::getline(gin, gheader);
    EXPECT_EQ(header, gheader);
    in.seekg(0);
    const auto rows = dtppo::sim::read_csv_columns(in, {"x", "y", "z", "rpm0"}, out);
    ASSERT_EQ(rows.size(), g.size());
    // Free-running: the whole file at 240 Hz, the first 0.5 s at 48 Hz (chaotic upstream, see PROVENANCE.md).
    const size_t n = c240 ? rows.size() : 24;
    double worst = 0;
    for (size_t k = 0; k < n; ++k)
      for (int i = 0; i < 3; ++i)
        worst = std::max(worst, std::fabs(rows[k][static_cast<size_t>(i)] - g[k].state.pos[i]));
    EXPECT_LE(worst, 1e-9) << name;
  }
}

TEST(simCli, RunPrintsTheMetricsTable) {
  const auto r =
      run("sim run --map I-10 --drones 3 --episodes 2 --policy straight --set sim.episode.max_seconds=5");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("r_trans"), std::string::npos);
  EXPECT_NE(r.out.find("mean"), std::string::npos);
  const auto rr = run("sim run --map III-50-test --policy random --set sim.episode.max_seconds=2");
  EXPECT_EQ(rr.code, 0) << rr.out;
}

TEST(simCli, RenderWritesAPng) {
  const std::string png = tmp("map.png");
  const auto r = run("sim render --map II-25 -o " + png);
  ASSERT_EQ(r.code, 0) << r.out;
  std::ifstream f(png, std::ios::binary);
  char sig[8] = {};
  f.read(sig, 8);
  EXPECT_EQ(std::string(sig + 1, 3), "PNG");
}

TEST(simCli, BadInputIsOneLineAndExit2) {
  for (const char* args :
       {"sim run --map IV-10", "sim run --map I-10 --drones 0", "sim run --map I-10 --set sim.ctrl_hz=100",
        "sim run --map I-10 --set sim.collision.response=explode", "sim run --map I-10 --policy clever",
        "sim render --map I-99 -o /tmp/x.png", "sim trace --actions /nonexistent.csv -o /tmp/x.csv"}) {
    const auto r = run(args);
    EXPECT_EQ(r.code, 2) << args << ": " << r.out;
    EXPECT_EQ(lines(r.out), 1) << args << ": " << r.out;
  }
}

}  // namespace
