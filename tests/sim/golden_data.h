// Loads the gym-pybullet-drones golden CSVs (tests/data/gpd, PROVENANCE.md).
#pragma once

#include <fstream>
#include <string>
#include <vector>

#include "sim/flight_trace.h"

namespace dtppo::sim::testing {

struct GoldenRow {
  Action action;
  QuadState state;
  double rpm[4];
  Eigen::Vector3d target_vel;
};

inline std::vector<GoldenRow> load_golden(const std::string& name) {
  const std::string path = std::string(DTPPO_DATA_DIR) + "/gpd/" + name;
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  const auto rows =
      read_csv_columns(in, {"act_x",  "act_y",  "act_z",  "act_m",     "x",         "y",        "z",  "roll",
                            "pitch",  "yaw",    "vx",     "vy",        "vz",        "wx",       "wy", "wz",
                            "rpm0",   "rpm1",   "rpm2",   "rpm3",      "qx",        "qy",       "qz", "qw",
                            "p_body", "q_body", "r_body", "target_vx", "target_vy", "target_vz"},
                       path);
  std::vector<GoldenRow> out;
  for (const auto& r : rows) {
    GoldenRow g;
    g.action = {r[0], r[1], r[2], r[3]};
    g.state.pos = {r[4], r[5], r[6]};
    g.state.rpy = {r[7], r[8], r[9]};
    g.state.vel = {r[10], r[11], r[12]};
    g.state.ang_vel = {r[13], r[14], r[15]};
    for (int i = 0; i < 4; ++i) g.rpm[i] = r[16 + i];
    g.state.quat = {r[20], r[21], r[22], r[23]};
    g.state.body_rates = {r[24], r[25], r[26]};
    g.target_vel = {r[27], r[28], r[29]};
    out.push_back(g);
  }
  return out;
}

}  // namespace dtppo::sim::testing
