// `dtppo sim trace`: fly one drone from rest under per-control-step actions and
// record one row per control step in the column layout of the gym-pybullet-drones
// golden CSVs (the state at the START of the step, the RPMs applied during it).
#pragma once

#include <Eigen/Core>
#include <array>
#include <iosfwd>
#include <string>
#include <vector>

#include "sim/quad_flight.h"

namespace dtppo::sim {

using Action = std::array<double, 4>;

struct TraceRow {
  double t = 0;
  Action action{};
  QuadState state;
  std::array<double, 4> rpm{};
  Eigen::Vector3d target_vel = Eigen::Vector3d::Zero();
};

std::vector<TraceRow> fly_trace(const FlightDef& f, const std::vector<Action>& actions,
                                const Eigen::Vector3d& init_pos);

// The golden CSV header (31 columns) and rows, 17 significant digits.
void write_trace_csv(std::ostream& out, const std::vector<TraceRow>& rows);

// Reads a CSV with a header; returns the named columns of every row. Throws
// std::invalid_argument naming a missing column or a bad number.
std::vector<std::vector<double>> read_csv_columns(std::istream& in, const std::vector<std::string>& columns,
                                                  const std::string& source);

// Reads act_x, act_y, act_z, act_m.
std::vector<Action> read_actions_csv(std::istream& in, const std::string& source);

}  // namespace dtppo::sim
