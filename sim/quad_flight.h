// One drone flown like VelocityAviary: a velocity action -> DSLPIDControl ->
// RPMs held over the physics sub-steps of one control step.
#pragma once

#include "sim/drone_model.h"
#include "sim/dsl_pid_control.h"
#include "sim/quad_state.h"
#include "sim/rates.h"
#include "sim/velocity_action.h"

namespace dtppo::sim {

// The constant part of flying a drone.
struct FlightDef {
  DroneParams drone = DefaultCf2x();
  DslPidGains gains = DefaultDslPidGains();
  RatesDef rates = DefaultRates();
  double speed_limit = 0.25;  // m/s
  ActionMapping action_mapping = ActionMapping::VelocityAviary;
};

inline FlightDef DefaultFlightDef() {
  return FlightDef{};
}
void validate(const FlightDef& f);

// Computes the RPMs for `action` from the state at the start of the control
// step (without moving the drone).
void control_rpm(const FlightDef& f, const double action[4], const QuadState& s, DslPidState& c,
                 double rpm[4]);

// One control step: control_rpm, then substeps_per_ctrl DYN sub-steps. `rpm` receives the RPMs applied.
void control_step(const FlightDef& f, const double action[4], QuadState& s, DslPidState& c, double rpm[4]);

}  // namespace dtppo::sim
