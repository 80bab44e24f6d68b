// `dtppo tune map` (library): the tuner's solution for a preset hits the density
// as drawn, keeps the corridor and passes the path check; it works on another
// geometry too; bad definitions are clear errors.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "sim/map_generator.h"
#include "sim/map_presets.h"
#include "tune/map_tune.h"

using namespace dtppo;

namespace {

void expect_solution(const tune::MapTuneDef& def, const tune::MapTuneResult& r) {
  ASSERT_TRUE(r.ok) << r.name;
  EXPECT_LE(std::fabs(r.density_pct - r.target_pct), def.tolerance_pp) << r.name;
  EXPECT_TRUE(r.paths_ok);
  EXPECT_GE(r.min_corridor, def.base.corridor - 1e-9);
  EXPECT_GE(r.gen.size_hi - r.gen.size_lo, def.min_spread - 1e-9);
  EXPECT_GE(r.gen.size_lo, def.min_size - 1e-12);
  EXPECT_LE(r.gen.size_hi, 1.0);
  // The generator itself, with the result: no fix-up needed.
  sim::MapDef base = def.base;
  base.gen = r.gen;
  const sim::Map m = sim::generate_map(sim::preset_map(r.name, base));
  EXPECT_EQ(m.growth, 1.0);
  EXPECT_FALSE(m.fallback);
  EXPECT_NEAR(100 * m.density, r.density_pct, 1e-9);
  EXPECT_EQ(static_cast<int>(m.obstacles.size()), r.gen.count);
  std::printf(
      "%-10s count %2d pillars %2d size %.3f..%.3f height %.3f..%.3f drawn %.3f%% eval layouts %.2f%% "
      "(sd %.2f, %d fixed up) corridor %.3f m, %d candidates, %ld evaluations\n",
      r.name.c_str(), r.gen.count, r.gen.pillars, r.gen.size_lo, r.gen.size_hi, r.gen.height_lo,
      r.gen.height_hi, r.density_pct, r.expected_pct, r.expected_sd_pct, r.eval_layouts_fixed_up,
      r.min_corridor, r.candidates, r.evaluations);
}

TEST(MapTune, SolvesAPresetOnTheDefaultGeometry) {
  const tune::MapTuneDef def = tune::DefaultMapTuneDef();
  for (const char* name : {"I-25", "II-50-test"}) expect_solution(def, tune::tune_map_preset(def, name));
}

TEST(MapTune, SolvesAMixedScenePresetOnAnotherGeometry) {
  tune::MapTuneDef def = tune::DefaultMapTuneDef();
  def.base.arena = {8, 8, 3};
  def.base.drones = 4;
  def.expectation_seeds = 4;
  def.max_evals = 120;
  expect_solution(def, tune::tune_map_preset(def, "III-25"));
}

TEST(MapTune, MinCorridorMeasuresTheNarrowestGap) {
  sim::MapDef d = sim::DefaultMapDef();
  sim::Obstacle o;
  o.center = {1.0, 1.0, 1.5};
  o.half = {0.5, 0.9, 1.5};  // 0.1 m from the cell border in y
  EXPECT_NEAR(tune::min_corridor(d, {o}), 0.2, 1e-12);
  o.half = {0.5, 0.5, 1.5};
  EXPECT_NEAR(tune::min_corridor(d, {o}), 1.0, 1e-12);
}

TEST(MapTune, BadDefinitionsAreClearErrors) {
  tune::MapTuneDef def = tune::DefaultMapTuneDef();
  EXPECT_THROW(tune::tune_map_preset(def, "IV-10"), std::invalid_argument);
  EXPECT_THROW(tune::tune_map_preset(def, "I-0"), std::invalid_argument);
  def.max_evals = 0;
  EXPECT_THROW(tune::tune_map_preset(def, "I-10"), std::invalid_argument);
  def = tune::DefaultMapTuneDef();
  def.margin_pp = 0.3;  // above the tolerance
  EXPECT_THROW(tune::validate(def), std::invalid_argument);
}

}  // namespace
