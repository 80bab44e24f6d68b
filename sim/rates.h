// Physics, controller and policy-decision rates. Each must divide the faster one.
#pragma once

namespace dtppo::sim {

struct RatesDef {
  int physics_hz = 240;  // DYN sub-step rate
  int ctrl_hz = 240;     // DSLPIDControl rate (gym-pybullet-drones examples: 48)
  int decision_hz = 48;  // policy rate: an action is held for ctrl_hz / decision_hz control steps

  int substeps_per_ctrl() const { return physics_hz / ctrl_hz; }
  int ctrl_per_decision() const { return ctrl_hz / decision_hz; }
  double physics_dt() const { return 1.0 / physics_hz; }
  double ctrl_dt() const { return 1.0 / ctrl_hz; }
};

inline RatesDef DefaultRates() {
  return RatesDef{};
}
// The profile of gym-pybullet-drones' pid_velocity.py example: 240 / 48 / 48 Hz.
inline RatesDef GymPybulletDronesRates() {
  return RatesDef{240, 48, 48};
}

// Throws std::invalid_argument naming the field (non-positive or not dividing).
void validate(const RatesDef& r);

}  // namespace dtppo::sim
