#include "sim/range_shield.h"

#include <cmath>
#include <stdexcept>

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
}

double shield_stop_speed(const RangeShieldDef& def, double gap) {
  const double a = def.brake_accel, t = def.reaction_time;
  if (gap <= 0) return gap / t;
  return -a * t + std::sqrt(a * a * t * t + 2 * a * gap);
}

namespace {

struct HalfSpace {
  double u[3];  // unit normal
  double c;     // v . u <= c
};

double dot(const double* a, const double* b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

// How far the drone's present velocity carries it along u before a new command takes hold: the
// velocity loop lags the command (and overshoots it), so the gap a command may use is smaller.
double lag_distance(const RangeShieldDef& def, const double* self_obs, const double* u) {
  return def.lag * std::fmax(0.0, dot(self_obs + kObsVel, u));
}

}  // namespace

void shield_velocity(const RangeShieldDef& def, double radius, const double* features, int n_rays,
                     const double* ray_dirs, double range, double speed_limit, double v[3]) {
  constexpr int kMaxConstraints = 256;
  HalfSpace hs[kMaxConstraints];
  int m = 0;
  const double* self_obs = features + kSlotObs;
  for (int k = 0; k < n_rays && m < kMaxConstraints; ++k) {
    const double* u = ray_dirs + 3 * k;
    const double gap = self_obs[kObsRangeScan + k] - radius - def.obstacle_margin;
    hs[m++] = {{u[0], u[1], u[2]}, shield_stop_speed(def, gap - lag_distance(def, self_obs, u))};
  }
  // Between two neighbouring rays that both hit, the surface they hit is taken to be the chord
  // between the hit points: for a wall at an angle to both rays (a corridor's side), the chord's nearest
  // point is the wall's, closer than either reading. The horizontal rays come first, evenly spaced
  // counter-clockwise (SensingDef), so ray k's neighbour is k + 1 (mod their count); they pair up only
  // when they are at most 60 degrees apart (6 or more rays).
  int h = 0;
  while (h < n_rays && ray_dirs[3 * h + 2] == 0) ++h;
  for (int k = 0; h >= 6 && k < h && m < kMaxConstraints; ++k) {
    const double* u = ray_dirs + 3 * k;
    const int next = (k + 1) % h;
    const double da = self_obs[kObsRangeScan + k], db = self_obs[kObsRangeScan + next];
    if (da >= range || db >= range) continue;
    const double* w = ray_dirs + 3 * next;
    const double a[3] = {da * u[0], da * u[1], 0}, b[3] = {db * w[0], db * w[1], 0};
    const double e[3] = {b[0] - a[0], b[1] - a[1], 0};
    const double len2 = dot(e, e);
    if (len2 <= 1e-12) continue;
    const double t = -dot(a, e) / len2;
    if (t <= 0 || t >= 1) continue;  // nearest at an end: the ray's own constraint covers it
    const double q[3] = {a[0] + t * e[0], a[1] + t * e[1], 0};
    const double dist = std::sqrt(dot(q, q));
    if (dist <= 1e-9) continue;
    const double n[3] = {q[0] / dist, q[1] / dist, 0};
    hs[m++] = {{n[0], n[1], n[2]},
               shield_stop_speed(def, dist - radius - def.obstacle_margin - lag_distance(def, self_obs, n))};
  }
  const int slot = slot_dim(n_rays);
  for (int j = 1; j <= kNeighbours && m < kMaxConstraints; ++j) {
    const double* s = features + j * slot;
    if (s[kSlotExists] <= 0) continue;
    const double* p = s + kSlotRelPos;
    const double dist = std::sqrt(dot(p, p));
    if (dist <= 1e-9) continue;
    const double n[3] = {p[0] / dist, p[1] / dist, p[2] / dist};
    // The neighbour's own velocity = its relative velocity + ours (the slot's obs is its own, but the
    // relative velocity is what a drone measures of a neighbour).
    const double* w = s + kSlotRelVel;
    const double* own = self_obs + kObsVel;
    const double vn[3] = {w[0] + own[0], w[1] + own[1], w[2] + own[2]};
    const double gap = dist - 2 * radius - def.drone_margin;
    hs[m++] = {{n[0], n[1], n[2]}, dot(vn, n) + 0.5 * shield_stop_speed(def, gap)};
  }
  for (int pass = 0; pass < def.passes; ++pass) {
    bool moved = false;
    for (int i = 0; i < m; ++i) {
      const double excess = dot(v, hs[i].u) - hs[i].c;
      if (excess <= 0) continue;
      for (int a = 0; a < 3; ++a) v[a] -= excess * hs[i].u[a];
      moved = true;
    }
    const double speed = std::sqrt(dot(v, v));
    if (speed > speed_limit) {
      for (int a = 0; a < 3; ++a) v[a] *= speed_limit / speed;
      moved = true;
    }
    if (!moved) break;
  }
}

}  // namespace dtppo::sim
