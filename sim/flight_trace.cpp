#include "sim/flight_trace.h"

#include <cstdio>
#include <istream>
#include <ostream>
#include <sstream>
#include <stdexcept>

#include "sim/velocity_action.h"

namespace dtppo::sim {

std::vector<TraceRow> fly_trace(const FlightDef& f, const std::vector<Action>& actions,
                                const Eigen::Vector3d& init_pos) {
  validate(f);
  std::vector<TraceRow> rows;
  rows.reserve(actions.size());
  QuadState s = state_at_rest(init_pos);
  DslPidState c;
  for (size_t k = 0; k < actions.size(); ++k) {
    TraceRow row;
    row.t = static_cast<double>(k) / f.rates.ctrl_hz;
    row.action = actions[k];
    row.state = s;
    row.target_vel = target_velocity(actions[k].data(), f.speed_limit, f.action_mapping);
    control_step(f, actions[k].data(), s, c, row.rpm.data());
    rows.push_back(row);
  }
  return rows;
}

void write_trace_csv(std::ostream& out, const std::vector<TraceRow>& rows) {
  out << "t,act_x,act_y,act_z,act_m,x,y,z,roll,pitch,yaw,vx,vy,vz,wx,wy,wz,rpm0,rpm1,rpm2,rpm3,"
         "qx,qy,qz,qw,p_body,q_body,r_body,target_vx,target_vy,target_vz\n";
  char buf[32];
  auto put = [&](double v, bool last = false) {
    std::snprintf(buf, sizeof buf, "%.17g", v);
    out << buf << (last ? '\n' : ',');
  };
  for (const auto& r : rows) {
    put(r.t);
    for (double a : r.action) put(a);
    const QuadState& s = r.state;
    for (int i = 0; i < 3; ++i) put(s.pos[i]);
    for (int i = 0; i < 3; ++i) put(s.rpy[i]);
    for (int i = 0; i < 3; ++i) put(s.vel[i]);
    for (int i = 0; i < 3; ++i) put(s.ang_vel[i]);
    for (double v : r.rpm) put(v);
    for (int i = 0; i < 4; ++i) put(s.quat[i]);
    for (int i = 0; i < 3; ++i) put(s.body_rates[i]);
    for (int i = 0; i < 3; ++i) put(r.target_vel[i], i == 2);
  }
}

std::vector<std::vector<double>> read_csv_columns(std::istream& in, const std::vector<std::string>& columns,
                                                  const std::string& source) {
  std::string line;
  if (!std::getline(in, line)) throw std::invalid_argument(source + ": empty CSV (no header)");
  std::vector<std::string> header;
  {
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) {
      while (!cell.empty() && (cell.back() == '\r' || cell.back() == ' ')) cell.pop_back();
      header.push_back(cell);
    }
  }
  std::vector<size_t> idx;
  for (const auto& c : columns) {
    size_t i = 0;
    while (i < header.size() && header[i] != c) ++i;
    if (i == header.size()) throw std::invalid_argument(source + ": missing column '" + c + "'");
    idx.push_back(i);
  }
  std::vector<std::vector<double>> rows;
  int lineno = 1;
  std::vector<std::string> cells;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty() || line == "\r") continue;
    cells.clear();
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    std::vector<double> row;
    for (size_t k = 0; k < idx.size(); ++k) {
      if (idx[k] >= cells.size())
        throw std::invalid_argument(source + ":" + std::to_string(lineno) + ": missing value for '" +
                                    columns[k] + "'");
      try {
        size_t used = 0;
        row.push_back(std::stod(cells[idx[k]], &used));
      } catch (const std::exception&) {
        throw std::invalid_argument(source + ":" + std::to_string(lineno) + ": bad number '" + cells[idx[k]] +
                                    "' in column '" + columns[k] + "'");
      }
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

std::vector<Action> read_actions_csv(std::istream& in, const std::string& source) {
  const auto rows = read_csv_columns(in, {"act_x", "act_y", "act_z", "act_m"}, source);
  std::vector<Action> out;
  out.reserve(rows.size());
  for (const auto& r : rows) out.push_back({r[0], r[1], r[2], r[3]});
  return out;
}

}  // namespace dtppo::sim
