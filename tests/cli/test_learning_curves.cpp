// The PNG canvas font and the learning-curve pieces: ticks, labels, metrics.csv parsing.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <stdexcept>

#include "cli/learning_curves.h"
#include "cli/png_canvas.h"

namespace fs = std::filesystem;
using namespace dtppo::cli;

namespace {

// The ink of one glyph at scale 1 as a 5x7 string of '#' and '.'.
std::string glyph(char ch) {
  Canvas c(6, 8);
  c.text(0, 0, std::string(1, ch), {0, 0, 0});
  std::string s;
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 6; ++x) {
      const bool ink = c.get(x, y) == Rgb{0, 0, 0};
      if (x == 5 || y == 7)
        EXPECT_FALSE(ink) << "glyph '" << ch << "' leaves its 5x7 box";
      else
        s += ink ? '#' : '.';
    }
  return s;
}

std::string write_file(const std::string& name, const std::string& text) {
  const fs::path p = fs::temp_directory_path() / "dtppo_lc_unit" / name;
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
  return p.string();
}

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return std::string("invalid_argument: ") + e.what();
  } catch (const std::runtime_error& e) {
    return std::string("runtime_error: ") + e.what();
  }
  return "no error";
}

}  // namespace

TEST(PngCanvas, EveryPrintableGlyphHasInkAndIsDistinct) {
  std::set<std::string> seen;
  for (char ch = 33; ch < 127; ++ch) {
    const std::string g = glyph(ch);
    EXPECT_NE(g.find('#'), std::string::npos) << "'" << ch << "' is blank";
    EXPECT_TRUE(seen.insert(g).second) << "'" << ch << "' looks like another glyph";
  }
  EXPECT_EQ(glyph(' '), std::string(35, '.'));
  EXPECT_EQ(glyph('\x7f'), glyph('?'));  // outside printable ASCII
}

TEST(PngCanvas, GlyphShapes) {
  EXPECT_EQ(glyph('1'),
            "..#.."
            ".##.."
            "..#.."
            "..#.."
            "..#.."
            "..#.."
            ".###.");
  EXPECT_EQ(glyph('-'),
            "....."
            "....."
            "....."
            "#####"
            "....."
            "....."
            ".....");
  EXPECT_EQ(glyph('L'),
            "#...."
            "#...."
            "#...."
            "#...."
            "#...."
            "#...."
            "#####");
}

TEST(PngCanvas, TextScalesAndAdvances) {
  EXPECT_EQ(Canvas::text_width("", 2), 0);
  EXPECT_EQ(Canvas::text_width("a", 1), 5);
  EXPECT_EQ(Canvas::text_width("ab", 2), 22);
  EXPECT_EQ(Canvas::text_height(3), 21);
  Canvas c(40, 30);
  c.text(2, 3, "L.", {200, 0, 0}, 3);  // 'L' column 0 is ink; each font pixel is 3x3
  for (int y = 3; y < 24; ++y)
    for (int x = 2; x < 5; ++x) EXPECT_EQ(c.get(x, y), (Rgb{200, 0, 0})) << x << "," << y;
  EXPECT_EQ(c.get(5, 3), (Rgb{255, 255, 255}));
  EXPECT_EQ(c.get(2 + 18 + 3, 3 + 18), (Rgb{200, 0, 0}));  // '.' one cell (18 px) on: row 5, column 1
  c.text(-100, -100, "clipped", {0, 0, 0}, 4);             // off the canvas: no crash
}

TEST(LearningCurves, NiceTicks) {
  const auto t = nice_ticks(0, 1, 5);
  ASSERT_EQ(t.size(), 6u);
  for (size_t i = 0; i < t.size(); ++i) EXPECT_NEAR(t[i], 0.2 * static_cast<double>(i), 1e-12);
  EXPECT_EQ(nice_ticks(0, 1.2e6, 5), (std::vector<double>{0, 250000, 500000, 750000, 1000000}));
  EXPECT_EQ(nice_ticks(0, 12, 5), (std::vector<double>{0, 2.5, 5, 7.5, 10}));
  const auto n = nice_ticks(-0.033, 0.071, 5);  // step 0.02
  ASSERT_EQ(n.size(), 5u);
  EXPECT_NEAR(n.front(), -0.02, 1e-15);
  EXPECT_EQ(n[1], 0.0);
  EXPECT_NEAR(n.back(), 0.06, 1e-15);
  EXPECT_EQ(nice_ticks(3, 3, 5), (std::vector<double>{3}));
}

TEST(LearningCurves, TickLabels) {
  EXPECT_EQ(tick_label(0, 0.2), "0");
  EXPECT_EQ(tick_label(0.4, 0.2), "0.4");
  EXPECT_EQ(tick_label(-0.05, 0.025), "-0.050");
  EXPECT_EQ(tick_label(750000, 250000), "0.75M");
  EXPECT_EQ(tick_label(3000, 1000), "3k");
  EXPECT_EQ(tick_label(15000, 2500), "15.0k");
  EXPECT_EQ(tick_label(40, 20), "40");
}

TEST(LearningCurves, DefaultLabelIsTheRunDirectory) {
  EXPECT_EQ(default_run_label("runs/quick/metrics.csv"), "quick");
  EXPECT_EQ(default_run_label("/tmp/a/b/../mappo/metrics.csv"), "mappo");
}

TEST(LearningCurves, ReadsTheColumnsAsked) {
  const auto p =
      write_file("ok.csv", "update,env_steps,entropy,note\n1,100,1.5,x\n\n2,200,nan,y\r\n3,300,-inf,z\n");
  const auto r = read_metrics_csv(p, {"entropy", "env_steps"}, "run");
  ASSERT_EQ(r.rows(), 3u);
  EXPECT_EQ(r.column("env_steps"), (std::vector<double>{100, 200, 300}));
  EXPECT_EQ(r.column("entropy")[0], 1.5);
  EXPECT_TRUE(std::isnan(r.column("entropy")[1]));
  EXPECT_EQ(r.column("entropy")[2], -INFINITY);
  EXPECT_THROW(r.column("update"), std::out_of_range);  // not asked for
}

TEST(LearningCurves, BadCsvNamesFileLineAndColumn) {
  const auto missing = write_file("missing.csv", "update,env_steps\n1,100\n");
  EXPECT_EQ(message_of([&] {
              read_metrics_csv(missing, {"env_steps", "entropy"}, "");
            }),
            "invalid_argument: " + missing + ":1: no column 'entropy' in the header");
  const auto text = write_file("text.csv", "env_steps,entropy\n1,2\n2,3\n3,abc\n");
  EXPECT_EQ(message_of([&] {
              read_metrics_csv(text, {"env_steps", "entropy"}, "");
            }),
            "invalid_argument: " + text + ":4: column 'entropy': 'abc' is not a number");
  const auto empty_cell = write_file("empty_cell.csv", "env_steps,entropy\n1,\n");
  EXPECT_EQ(message_of([&] {
              read_metrics_csv(empty_cell, {"env_steps", "entropy"}, "");
            }),
            "invalid_argument: " + empty_cell + ":2: column 'entropy': '' is not a number");
  const auto ragged = write_file("ragged.csv", "env_steps,entropy\n1,2,3\n");
  EXPECT_EQ(message_of([&] { read_metrics_csv(ragged, {"env_steps"}, ""); }),
            "invalid_argument: " + ragged + ":2: 3 cells, the header has 2");
  const auto header_only = write_file("header_only.csv", "env_steps,entropy\n");
  EXPECT_EQ(message_of([&] { read_metrics_csv(header_only, {"env_steps"}, ""); }),
            "invalid_argument: " + header_only + ": no rows after the header");
  const auto nothing = write_file("nothing.csv", "");
  EXPECT_NE(message_of([&] { read_metrics_csv(nothing, {"env_steps"}, ""); }).find(":1: no header"),
            std::string::npos);
  const std::string gone = (fs::temp_directory_path() / "dtppo_lc_unit" / "no-such.csv").string();
  EXPECT_EQ(message_of([&] { read_metrics_csv(gone, {"env_steps"}, ""); }),
            "runtime_error: " + gone + ": cannot open (No such file or directory)");
}

TEST(LearningCurves, PanelsAreTheIssueList) {
  const std::vector<std::string> want = {
      "env_steps", "mean_reward", "cf_success_rate", "success_rate",       "abs_r_col",
      "r_trans",   "r_free",      "entropy",         "explained_variance", "approx_kl"};
  EXPECT_EQ(learning_curve_columns(), want);
  EXPECT_THROW(plot_learning_curves({}, "/tmp/never.png"), std::invalid_argument);
}
