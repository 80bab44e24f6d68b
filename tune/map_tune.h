// Map generator tuning (`dtppo tune map`): for one named preset (scene,
// density, seed), find the obstacle count and size distribution
// (sim::ObstacleGenDef) whose layout, as drawn, hits the target density within
// a tolerance (0.25 percentage point of the arena volume, as the generator
// measures it), keeps the minimum corridor and passes the generator's path
// check.
//
// The problem, per preset: integers count (and, in scene III, pillars) are
// enumerated; for each, NLopt COBYLA solves over the continuous size (and
// height) ranges
//   min  ((E_k[D(x; seed_k)] - target) / 0.25 pp)^2 + ((D(x; seed) - target) / 0.05 pp)^2
//        + sum_i ((x_i - x_nom,i) / 0.1)^2
//   s.t. |D(x; seed) - target| <= tolerance - margin           (this preset's own layout)
//        size_hi - size_lo >= min_spread (height likewise)     (a distribution, not one size)
//        measured corridor >= MapDef::corridor                 (feasibility, with the path check)
//        min_size <= x <= 1                                    (bounds; 1 = the corridor limit)
// where D is the drawn density (sim::draft_obstacles, no fix-up), seed_k are
// the layouts `dtppo eval` flies for the preset (seed + 7919 k, k = 1..K, which
// the generator fixes up when they miss) and x_nom the automatic mode's
// distribution. The best (count, pillars) by objective + (pillar share / 0.1)^2
// wins. COBYLA because D is only piecewise smooth in x (sizes saturate at the
// corridor), the problem has nonlinear inequality constraints and no
// derivatives, and an evaluation is cheap (K + 1 obstacle drafts).
#pragma once

#include <string>
#include <vector>

#include "sim/map_def.h"

namespace dtppo::tune {

struct MapTuneDef {
  sim::MapDef base =
      sim::DefaultMapDef();    // geometry: arena, cell, corridor (scene/density/seed from the name)
  double tolerance_pp = 0.25;  // |drawn density - target| at the preset's seed
  double margin_pp = 0.05;     // COBYLA aims inside tolerance - margin
  int expectation_seeds = 16;  // K eval layouts in the expected-density term
  double min_size = 0.2;       // lower bound of size_lo and height_lo (no slivers)
  double min_spread = 0.1;     // size_hi - size_lo >= this (height likewise)
  int max_evals = 300;         // COBYLA evaluations per (count, pillars)
};

inline MapTuneDef DefaultMapTuneDef() {
  return MapTuneDef{};
}

// Throws std::invalid_argument naming the bad field.
void validate(const MapTuneDef& d);

struct MapTuneResult {
  std::string name;
  sim::ObstacleGenDef gen;
  bool ok = false;  // a feasible solution was found and verified with generate_map
  double target_pct = 0;
  double density_pct = 0;          // the preset's own layout as drawn (no fix-up)
  double expected_pct = 0;         // mean drawn density over the K eval layouts
  double expected_sd_pct = 0;      // their standard deviation
  int eval_layouts_fixed_up = 0;   // of the K: how many miss the tolerance and get the fix-up
  int eval_layouts_fallback = 0;   // of those: how many needed the automatic mode
  double eval_growth_max_dev = 0;  // largest |growth - 1| of the fixed-up ones
  double min_corridor = 0;         // m, narrowest gap between an obstacle and its cell border, x 2
  bool paths_ok = false;           // generate_map's path check (every start reaches its goal)
  double objective = 0;
  int candidates = 0;    // (count, pillars) pairs COBYLA ran on
  long evaluations = 0;  // objective evaluations in total
};

// Throws std::invalid_argument for a bad name or definition.
MapTuneResult tune_map_preset(const MapTuneDef& def, const std::string& name);

// Narrowest corridor (m) a set of obstacles leaves along the cell borders of
// def's grid: twice the smallest distance from an obstacle's footprint to the
// border of the cell holding its centre.
double min_corridor(const sim::MapDef& def, const std::vector<sim::Obstacle>& obstacles);

// The results as YAML (with the figures), and as the C++ rows of the table in
// sim/map_presets.cpp.
std::string tuned_maps_yaml(const MapTuneDef& def, const std::vector<MapTuneResult>& results);
std::string tuned_maps_cpp(const std::vector<MapTuneResult>& results);

}  // namespace dtppo::tune
