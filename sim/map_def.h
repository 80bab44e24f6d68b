// What a map is made of (Box2D-style definition struct with defaults) and the
// generated map itself (part of the constant model of an env).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "sim/obstacle.h"

namespace dtppo::sim {

// I: square pillars, II: cylinders (both floor to ceiling), III: mixed 3D
// (boxes and cylinders of random height, spheres, floating blocks).
enum class Scene : std::uint8_t { I = 1, II = 2, III = 3 };

const char* scene_name(Scene s);  // "I", "II", "III"

struct ArenaDef {
  double size_x = 10, size_y = 10, size_z = 3;  // m; the arena is [0,x] x [0,y] x [0,z], z up
};

// How many obstacles a map gets and how big they are (`dtppo tune map` solves
// for these per preset, see docs/TUNE.md). count 0 is the automatic mode: fill
// cells in random order at the default distribution, the last obstacle shrunk
// (or every obstacle grown) to hit the density exactly.
struct ObstacleGenDef {
  int count = 0;    // obstacles, at most one per cell; 0 = automatic
  int pillars = 0;  // scene III: how many of them are floor-to-ceiling boxes (<= count)
  // Uniform distributions of the footprint (fraction of the cell's free square,
  // so <= 1 keeps the corridor) and, in scene III, of the height of floor
  // shapes (fraction of the arena height). Floating blocks keep 0.2..0.6.
  double size_lo = 0.45, size_hi = 1.0;
  double height_lo = 0.3, height_hi = 1.0;
};

struct MapDef {
  Scene scene = Scene::I;
  double density_pct = 10;  // obstacle volume / arena volume, percent, in [0, 60]
  std::uint64_t seed = 1;
  ArenaDef arena;
  int drones = 8;
  double drone_radius = 0.06;  // m (CF2X collision radius)
  // Obstacles sit in a grid of cells (about cell_size wide) and keep `corridor`
  // metres free along every cell border, floor to ceiling: the corridor network
  // is what guarantees a path at drone_radius + path_margin.
  double cell_size = 2.0;
  double corridor = 0.24;
  double path_margin = 0.04;     // m, clearance beyond the drone radius the path check demands
  double start_z_spacing = 0.5;  // m between start altitudes sharing a grid node
  ObstacleGenDef gen;            // count 0: automatic
  // With gen.count > 0: a drawn layout off by more than this from density_pct
  // gets the exact fix-up (one growth factor on every obstacle's size).
  double density_tolerance_pp = 0.25;
};

inline MapDef DefaultMapDef() {
  return MapDef{};
}

struct Map {
  MapDef def;
  std::vector<Obstacle> obstacles;
  std::vector<Eigen::Vector3d> starts, goals;  // one per drone
  // Every start/goal slot of the layout (both directions of every node pair at
  // every altitude); all are path-checked. Episodes may draw from them
  // (EpisodeDef::random_starts).
  std::vector<Eigen::Vector3d> slot_starts, slot_goals;
  double density = 0;  // achieved, fraction of the arena volume
  // How the density was reached with gen.count > 0: growth 1 = the drawn
  // layout was within density_tolerance_pp as drawn; otherwise every size
  // fraction was scaled by `growth` (capped at the corridor). `fallback`: the
  // tuned count could not reach the density and the automatic mode ran.
  double growth = 1;
  bool fallback = false;
};

// Throws std::invalid_argument naming the first bad field.
void validate(const MapDef& d);

}  // namespace dtppo::sim
