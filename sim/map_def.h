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
};

// Throws std::invalid_argument naming the first bad field.
void validate(const MapDef& d);

}  // namespace dtppo::sim
