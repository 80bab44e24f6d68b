#include "sim/quad_flight.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "sim/quad_dynamics.h"
#include "sim/velocity_action.h"

namespace dtppo::sim {

void validate(const DroneParams& p) {
  auto pos = [](double v, const char* name) {
    if (!(v > 0) || !std::isfinite(v))
      throw std::invalid_argument(std::string("drone.") + name + " must be > 0");
  };
  pos(p.mass, "mass");
  pos(p.arm, "arm");
  pos(p.kf, "kf");
  pos(p.km, "km");
  pos(p.ixx, "ixx");
  pos(p.iyy, "iyy");
  pos(p.izz, "izz");
  pos(p.thrust2weight, "thrust2weight");
  pos(p.g, "g");
  pos(p.collision_radius, "collision_radius");
}

void validate(const RatesDef& r) {
  if (r.physics_hz <= 0) throw std::invalid_argument("sim.physics_hz must be > 0");
  if (r.ctrl_hz <= 0) throw std::invalid_argument("sim.ctrl_hz must be > 0");
  if (r.decision_hz <= 0) throw std::invalid_argument("sim.decision_hz must be > 0");
  if (r.physics_hz % r.ctrl_hz != 0)
    throw std::invalid_argument("sim.ctrl_hz (" + std::to_string(r.ctrl_hz) +
                                ") must divide sim.physics_hz (" + std::to_string(r.physics_hz) + ")");
  if (r.ctrl_hz % r.decision_hz != 0)
    throw std::invalid_argument("sim.decision_hz (" + std::to_string(r.decision_hz) +
                                ") must divide sim.ctrl_hz (" + std::to_string(r.ctrl_hz) + ")");
}

void validate(const FlightDef& f) {
  validate(f.drone);
  validate(f.rates);
  if (!(f.speed_limit > 0) || !std::isfinite(f.speed_limit))
    throw std::invalid_argument("sim.speed_limit must be > 0");
}

void control_rpm(const FlightDef& f, const double action[4], const QuadState& s, DslPidState& c,
                 double rpm[4]) {
  const Eigen::Vector3d tv = target_velocity(action, f.speed_limit, f.action_mapping);
  dsl_pid_compute(f.drone, f.gains, f.rates.ctrl_dt(), s, s.pos, tv, s.rpy[2], c, rpm);
}

void control_step(const FlightDef& f, const double action[4], QuadState& s, DslPidState& c, double rpm[4]) {
  control_rpm(f, action, s, c, rpm);
  const int n = f.rates.substeps_per_ctrl();
  const double dt = f.rates.physics_dt();
  for (int i = 0; i < n; ++i) dyn_substep(f.drone, rpm, dt, s);
}

}  // namespace dtppo::sim
