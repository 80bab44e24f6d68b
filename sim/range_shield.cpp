#include "sim/range_shield.h"

#include <cmath>
#include <stdexcept>

#include "dtppo/formats/range_shield.h"
#include "sim/observation_layout.h"

namespace dtppo::sim {

RangeShieldDef DefaultRangeShieldDef() {
  return RangeShieldDef{};
}

void validate(const RangeShieldDef& d) {
  auto finite_at_least = [](double v, double lo) { return std::isfinite(v) && v >= lo; };
  if (!finite_at_least(d.obstacle_margin, 0))
    throw std::invalid_argument("sim.shield.obstacle_margin must be finite and >= 0");
  if (!finite_at_least(d.drone_margin, 0))
    throw std::invalid_argument("sim.shield.drone_margin must be finite and >= 0");
  if (!(finite_at_least(d.brake_accel, 0) && d.brake_accel > 0))
    throw std::invalid_argument("sim.shield.brake_accel must be finite and > 0");
  if (!(finite_at_least(d.reaction_time, 0) && d.reaction_time > 0))
    throw std::invalid_argument("sim.shield.reaction_time must be finite and > 0");
  if (!finite_at_least(d.lag, 0)) throw std::invalid_argument("sim.shield.lag must be finite and >= 0");
  if (d.passes < 1 || d.passes > 1000) throw std::invalid_argument("sim.shield.passes must be in [1, 1000]");
  if (!(finite_at_least(d.face_tolerance, 0) && d.face_tolerance <= 1))
    throw std::invalid_argument("sim.shield.face_tolerance must be in [0, 1] m");
  if (!(finite_at_least(d.circle_tolerance, 0) && d.circle_tolerance <= 1))
    throw std::invalid_argument("sim.shield.circle_tolerance must be in [0, 1] m");
}

formats::RangeShieldParams<double> shield_params(const RangeShieldDef& def, double radius, int n_rays,
                                                 const double* ray_dirs, double range, double speed_limit) {
  return {def.obstacle_margin,
          def.drone_margin,
          def.brake_accel,
          def.reaction_time,
          def.lag,
          def.passes,
          radius,
          range,
          speed_limit,
          n_rays,
          ray_dirs,
          def.face_tolerance,
          def.circle_tolerance};
}

double shield_stop_speed(const RangeShieldDef& def, double gap) {
  return formats::shield_stop_speed(shield_params(def, 0, 0, nullptr, 0, 0), gap);
}

void shield_velocity(const RangeShieldDef& def, double radius, const double* features, int n_rays,
                     const double* ray_dirs, double range, double speed_limit, double v[3]) {
  const double* self_obs = features + kSlotObs;
  const int slot = slot_dim(n_rays);
  const double* first = features + slot;  // neighbour slots follow the drone's own
  const formats::RangeShieldInput<double> in{
      self_obs + kObsRangeScan, self_obs + kObsVel,  kNeighbours,        slot,
      first + kSlotExists,      first + kSlotRelPos, first + kSlotRelVel};
  formats::range_shield(shield_params(def, radius, n_rays, ray_dirs, range, speed_limit), in, v);
}

}  // namespace dtppo::sim
