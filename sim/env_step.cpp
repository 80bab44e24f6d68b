#include "sim/env_step.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "sim/observation_layout.h"
#include "sim/range_shield.h"
#include "sim/rng.h"
#include "sim/velocity_action.h"

namespace dtppo::sim {
namespace {

constexpr int kMaxContacts = 16;

// Executed action: clipped to [-1, 1]; NaN becomes 0 (no command), never a crash.
double clip1(double v) {
  return v != v ? 0.0 : std::min(1.0, std::max(-1.0, v));
}

void write_observation(const WorldModel& m, const EnvData& d, int i, double* o) {
  const DroneData& dr = d.drones[static_cast<size_t>(i)];
  const QuadState& s = dr.state;
  const Eigen::Vector3d& goal = d.goals[static_cast<size_t>(i)];
  for (int k = 0; k < 3; ++k) {
    o[kObsGoalRel + k] = goal[k] - s.pos[k];
    o[kObsRpy + k] = s.rpy[k];
    o[kObsVel + k] = s.vel[k];
    o[kObsAngVel + k] = s.ang_vel[k];
  }
  o[kObsAltitude] = s.pos[2];
  std::memcpy(o + kObsActionHistory,
              d.action_history.data() + static_cast<size_t>(i) * kActionHistory * kActionDim,
              sizeof(double) * kActionHistory * kActionDim);
  const double range = m.def().sensing.ray_range;
  const auto& dirs = m.ray_dirs();
  for (size_t r = 0; r < dirs.size(); ++r)
    o[kObsRangeScan + static_cast<int>(r)] = m.world().ray(s.pos, dirs[r], range);
}

void write_slot(const WorldModel& m, const EnvData& d, int self, int j, double* slot) {
  const int od = m.obs_dim();
  const DroneData& a = d.drones[static_cast<size_t>(self)];
  const DroneData& b = d.drones[static_cast<size_t>(j)];
  double rel_pos[3], rel_vel[3];
  for (int k = 0; k < 3; ++k) {
    rel_pos[k] = b.state.pos[k] - a.state.pos[k];
    rel_vel[k] = b.state.vel[k] - a.state.vel[k];
  }
  formats::pack_slot(slot, od, d.obs.data() + static_cast<size_t>(j) * static_cast<size_t>(od), rel_pos,
                     rel_vel, b.prev_action, b.prev_reward);
}

void write_features(const WorldModel& m, EnvData& d) {
  const int n = m.drones(), fd = m.feature_dim(), sd = slot_dim(m.rays());
  const double range2 = m.def().sensing.neighbour_range * m.def().sensing.neighbour_range;
  std::fill(d.features.begin(), d.features.end(), 0.0);
  for (int i = 0; i < n; ++i) {
    double* f = d.features.data() + static_cast<size_t>(i) * static_cast<size_t>(fd);
    write_slot(m, d, i, i, f);
    for (int k = 0; k < 3; ++k) f[kSlotRelPos + k] = f[kSlotRelVel + k] = 0.0;
    // Top kNeighbours active drones within range, nearest first (ties: lower index).
    int cnt = 0;
    for (int j = 0; j < n; ++j) {
      if (j == i || !d.drones[static_cast<size_t>(j)].active) continue;
      const double d2 =
          (d.drones[static_cast<size_t>(j)].state.pos - d.drones[static_cast<size_t>(i)].state.pos)
              .squaredNorm();
      if (d2 > range2) continue;
      d.neighbour_idx[static_cast<size_t>(cnt)] = j;
      d.neighbour_d2[static_cast<size_t>(cnt)] = d2;
      ++cnt;
    }
    for (int slot = 0; slot < std::min(cnt, kNeighbours); ++slot) {
      int best = slot;
      for (int c = slot + 1; c < cnt; ++c) {
        const auto uc = static_cast<size_t>(c), ub = static_cast<size_t>(best);
        if (d.neighbour_d2[uc] < d.neighbour_d2[ub] ||
            (d.neighbour_d2[uc] == d.neighbour_d2[ub] && d.neighbour_idx[uc] < d.neighbour_idx[ub]))
          best = c;
      }
      std::swap(d.neighbour_idx[static_cast<size_t>(slot)], d.neighbour_idx[static_cast<size_t>(best)]);
      std::swap(d.neighbour_d2[static_cast<size_t>(slot)], d.neighbour_d2[static_cast<size_t>(best)]);
      write_slot(m, d, i, d.neighbour_idx[static_cast<size_t>(slot)], f + (1 + slot) * sd);
    }
  }
}

// The onboard shield (sim/range_shield.h) on drone i's clipped action, from the feature row the policy
// acted on (written at the end of the previous step, so the drone's state is the same): the executed
// action becomes the one that flies the filtered velocity.
static_assert(sizeof(Eigen::Vector3d) == 3 * sizeof(double), "ray_dirs() is read as a flat array");
void shield_action(const WorldModel& m, const EnvData& d, int i, double a[4]) {
  const FlightDef& f = m.def().flight;
  const Eigen::Vector3d t = target_velocity(a, f.speed_limit, f.action_mapping);
  double v[3] = {t[0], t[1], t[2]};
  shield_velocity(m.def().shield, f.drone.collision_radius,
                  d.features.data() + static_cast<size_t>(i) * static_cast<size_t>(m.feature_dim()), m.rays(),
                  m.ray_dirs().front().data(), m.def().sensing.ray_range, f.speed_limit, v);
  velocity_to_action(Eigen::Vector3d(v[0], v[1], v[2]), f.speed_limit, f.action_mapping, a);
}

// Pushes drone i out of its contacts and removes the velocity into them.
void bounce(DroneData& dr, const Contact* c, int n) {
  for (int k = 0; k < n; ++k) {
    dr.state.pos += c[k].depth * c[k].normal;
    const double vn = dr.state.vel.dot(c[k].normal);
    if (vn < 0) dr.state.vel -= vn * c[k].normal;
  }
}

void resolve_collisions(const WorldModel& m, EnvData& d) {
  const int n = m.drones();
  const double r = m.def().flight.drone.collision_radius;
  const bool terminate = m.def().episode.response == CollisionResponse::Terminate;
  Contact* contacts = d.contacts.data();
  for (int i = 0; i < n; ++i) {
    DroneData& dr = d.drones[static_cast<size_t>(i)];
    if (!dr.active) continue;
    // Swept test: samples at most r/2 apart along the control step's path, so
    // nothing thinner than the drone can be skipped over.
    const Eigen::Vector3d from = d.step_start[static_cast<size_t>(i)], to = dr.state.pos;
    const int samples = std::max(1, static_cast<int>(std::ceil((to - from).norm() / (0.5 * r))));
    for (int s = 1; s <= samples; ++s) {
      const Eigen::Vector3d p =
          s == samples ? to : Eigen::Vector3d(from + (to - from) * (double(s) / samples));
      int nc = m.world().obstacle_contacts(p, r, contacts, kMaxContacts);
      nc += m.world().arena_contacts(p, r, contacts + nc, kMaxContacts - nc);
      if (nc == 0) continue;
      d.collided[static_cast<size_t>(i)] = 1;
      dr.state.pos = p;
      if (!terminate) bounce(dr, contacts, nc);
      break;
    }
  }
  // Drone-drone: sphere-sphere, swept: the closest approach of the two straight
  // paths of this control step, so fast drones cannot pass through each other.
  const double contact2 = 4 * r * r;
  for (int i = 0; i < n; ++i) {
    DroneData& a = d.drones[static_cast<size_t>(i)];
    if (!a.active) continue;
    const Eigen::Vector3d a0 = d.step_start[static_cast<size_t>(i)];
    for (int j = i + 1; j < n; ++j) {
      DroneData& b = d.drones[static_cast<size_t>(j)];
      if (!b.active) continue;
      const Eigen::Vector3d b0 = d.step_start[static_cast<size_t>(j)];
      Eigen::Vector3d delta = b.state.pos - a.state.pos;
      if (delta.squaredNorm() >= contact2) {
        const Eigen::Vector3d d0 = b0 - a0, dd = delta - d0;
        const double len2 = dd.squaredNorm();
        const double t = len2 > 0 ? std::min(1.0, std::max(0.0, -d0.dot(dd) / len2)) : 1.0;
        if ((d0 + t * dd).squaredNorm() >= contact2) continue;
        // They crossed inside the step: continue from the closest approach.
        a.state.pos = a0 + t * (a.state.pos - a0);
        b.state.pos = b0 + t * (b.state.pos - b0);
        delta = b.state.pos - a.state.pos;
      }
      const double dist2 = delta.squaredNorm();
      d.collided[static_cast<size_t>(i)] = d.collided[static_cast<size_t>(j)] = 1;
      d.drone_contact[static_cast<size_t>(i)] = d.drone_contact[static_cast<size_t>(j)] = 1;
      if (terminate) continue;
      const double dist = std::sqrt(dist2);
      const Eigen::Vector3d nrm = dist > 1e-12 ? Eigen::Vector3d(delta / dist) : Eigen::Vector3d::UnitX();
      const double push = (2 * r - dist) / 2;
      a.state.pos -= push * nrm;
      b.state.pos += push * nrm;
      const double vrel = (b.state.vel - a.state.vel).dot(nrm);
      if (vrel < 0) {
        a.state.vel += 0.5 * vrel * nrm;
        b.state.vel -= 0.5 * vrel * nrm;
      }
    }
  }
  if (terminate)
    for (int i = 0; i < n; ++i)
      if (d.collided[static_cast<size_t>(i)] && d.drones[static_cast<size_t>(i)].active) {
        d.drones[static_cast<size_t>(i)].active = false;
        d.terminated[static_cast<size_t>(i)] = 1;
      }
}

// Distance from drone i's surface to the nearest obstacle, arena face or other active drone's surface,
// capped at `cap`.
double surface_clearance(const WorldModel& m, const EnvData& d, int i, double cap) {
  const double r = m.def().flight.drone.collision_radius;
  const Eigen::Vector3d& p = d.drones[static_cast<size_t>(i)].state.pos;
  double c = m.world().clearance(p, cap + r) - r;
  for (int j = 0; j < m.drones(); ++j) {
    if (j == i || !d.drones[static_cast<size_t>(j)].active) continue;
    c = std::min(c, (d.drones[static_cast<size_t>(j)].state.pos - p).norm() - 2 * r);
  }
  return std::min(c, cap);
}

void finish_metrics(const WorldModel& m, EnvData& d) {
  EpisodeMetrics& e = d.metrics;
  e = EpisodeMetrics{};
  e.drones = m.drones();
  e.steps = d.step;
  int arrived = 0;
  double ttg = 0;
  for (const auto& dr : d.drones) {
    e.mean_r_trans += dr.stats.sum_r_trans;
    e.mean_abs_r_col += dr.stats.sum_abs_r_col;
    e.mean_r_free += dr.stats.sum_r_free;
    e.mean_reward += dr.stats.sum_reward;
    e.mean_collision_steps += dr.stats.collision_steps;
    if (dr.stats.success) {
      ++arrived;
      ttg += dr.stats.time_to_goal;
    }
    if (dr.stats.crashed) {
      e.crash_rate += 1;
      e.crash_drone_rate += dr.stats.crashed_into_drone ? 1 : 0;
    } else if (dr.stats.success) {
      ++e.collision_free_arrivals;
      e.sum_time_to_goal_cf += dr.stats.time_to_goal;
    } else {
      e.timeout_rate += 1;
    }
  }
  const double n = e.drones;
  e.mean_r_trans /= n;
  e.mean_abs_r_col /= n;
  e.mean_r_free /= n;
  e.mean_reward /= n;
  e.mean_collision_steps /= n;
  e.success_rate = arrived / n;
  e.collision_free_success_rate = e.collision_free_arrivals / n;
  e.crash_rate /= n;
  e.crash_drone_rate /= n;
  e.timeout_rate /= n;
  e.mean_time_to_goal = arrived > 0 ? ttg / arrived : -1;
  for (auto t : d.truncated) e.truncated = e.truncated || t;
}

// Random distinct start/goal slots; falls back to the map's own layout if the
// greedy draw cannot place every drone (it always can for the map's drone count
// in practice, since that layout is one of the candidates).
void draw_starts(const WorldModel& m, EnvData& d, std::uint64_t seed) {
  const Map& map = m.map();
  const double sep = 2 * (map.def.drone_radius + map.def.path_margin);
  Rng rng(seed * 0x9E3779B97F4A7C15ull + 0x5851F42D4C957F2Dull);
  for (size_t k = 0; k < d.slot_order.size(); ++k) d.slot_order[k] = static_cast<int>(k);
  for (size_t k = d.slot_order.size(); k > 1; --k) std::swap(d.slot_order[k - 1], d.slot_order[rng.below(k)]);
  size_t chosen = 0;
  for (size_t k = 0; k < d.slot_order.size() && chosen < d.starts.size(); ++k) {
    const auto s = static_cast<size_t>(d.slot_order[k]);
    bool ok = true;
    for (size_t c = 0; c < chosen && ok; ++c)
      ok = (map.slot_starts[s] - d.starts[c]).norm() >= sep &&
           (map.slot_goals[s] - d.goals[c]).norm() >= sep &&
           (map.slot_starts[s] - d.goals[c]).norm() >= sep && (map.slot_goals[s] - d.starts[c]).norm() >= sep;
    if (!ok) continue;
    d.starts[chosen] = map.slot_starts[s];
    d.goals[chosen] = map.slot_goals[s];
    ++chosen;
  }
  if (chosen < d.starts.size())
    for (size_t i = 0; i < d.starts.size(); ++i) d.starts[i] = map.starts[i], d.goals[i] = map.goals[i];
}

}  // namespace

EnvData make_env_data(const WorldModel& m) {
  const auto n = static_cast<size_t>(m.drones());
  EnvData d;
  d.drones.resize(n);
  d.action_history.assign(n * kActionHistory * kActionDim, 0.0);
  d.obs.assign(n * static_cast<size_t>(m.obs_dim()), 0.0);
  d.features.assign(n * static_cast<size_t>(m.feature_dim()), 0.0);
  d.reward.assign(n, 0.0);
  d.r_trans.assign(n, 0.0);
  d.r_col.assign(n, 0.0);
  d.r_free.assign(n, 0.0);
  d.terminated.assign(n, 0);
  d.truncated.assign(n, 0);
  d.collided.assign(n, 0);
  d.drone_contact.assign(n, 0);
  d.contacts.resize(kMaxContacts);
  d.step_start.resize(n);
  d.acting.assign(n, 0);
  d.neighbour_idx.resize(n);
  d.neighbour_d2.resize(n);
  d.starts = m.map().starts;
  d.goals = m.map().goals;
  d.slot_order.resize(m.map().slot_starts.size());
  env_reset(m, d);
  return d;
}

void env_reset(const WorldModel& m, EnvData& d, std::uint64_t episode_seed) {
  const int n = m.drones();
  if (m.def().episode.random_starts) draw_starts(m, d, episode_seed);
  for (int i = 0; i < n; ++i) {
    DroneData& dr = d.drones[static_cast<size_t>(i)];
    dr = DroneData{};
    dr.state = state_at_rest(d.starts[static_cast<size_t>(i)]);
    dr.prev_dist = (d.goals[static_cast<size_t>(i)] - dr.state.pos).norm();
  }
  std::fill(d.action_history.begin(), d.action_history.end(), 0.0);
  std::fill(d.reward.begin(), d.reward.end(), 0.0);
  std::fill(d.r_trans.begin(), d.r_trans.end(), 0.0);
  std::fill(d.r_col.begin(), d.r_col.end(), 0.0);
  std::fill(d.r_free.begin(), d.r_free.end(), 0.0);
  std::fill(d.terminated.begin(), d.terminated.end(), 0);
  std::fill(d.truncated.begin(), d.truncated.end(), 0);
  std::fill(d.collided.begin(), d.collided.end(), 0);
  std::fill(d.drone_contact.begin(), d.drone_contact.end(), 0);
  d.step = 0;
  d.done = false;
  d.metrics = EpisodeMetrics{};
  for (int i = 0; i < n; ++i)
    write_observation(m, d, i, d.obs.data() + static_cast<size_t>(i) * static_cast<size_t>(m.obs_dim()));
  write_features(m, d);
}

void env_step(const WorldModel& m, EnvData& d, const double* actions) {
  const int n = m.drones();
  const SimDef& def = m.def();
  const FlightDef& f = def.flight;
  const RewardDef& rw = def.reward;
  // Clear this step's outputs; clip (and shield) the actions of the drones still flying.
  for (int i = 0; i < n; ++i) {
    const auto u = static_cast<size_t>(i);
    d.collided[u] = d.drone_contact[u] = d.terminated[u] = d.truncated[u] = 0;
    d.reward[u] = d.r_trans[u] = d.r_col[u] = d.r_free[u] = 0;
    if (!d.drones[u].active) continue;
    for (int k = 0; k < 4; ++k) d.drones[u].prev_action[k] = clip1(actions[4 * i + k]);
    if (def.shield.enabled) shield_action(m, d, i, d.drones[u].prev_action);
  }
  // Which drones act this step (active at its start): arrivals and crashes below change `active`.
  std::vector<std::uint8_t>& acting = d.acting;
  for (int i = 0; i < n; ++i) acting[static_cast<size_t>(i)] = d.drones[static_cast<size_t>(i)].active;

  double rpm[4];
  const double goal_r2 = rw.goal_radius * rw.goal_radius;
  for (int i = 0; i < n; ++i) d.drones[static_cast<size_t>(i)].in_goal = false;
  for (int c = 0; c < f.rates.ctrl_per_decision(); ++c) {
    for (int i = 0; i < n; ++i) {
      DroneData& dr = d.drones[static_cast<size_t>(i)];
      if (!dr.active) continue;
      d.step_start[static_cast<size_t>(i)] = dr.state.pos;
      control_step(f, dr.prev_action, dr.state, dr.ctrl, rpm);
    }
    resolve_collisions(m, d);
    // Arrival is judged on the flown path at the control rate, not only where the decision steps
    // sample it: at 6 Hz and 1 m/s a drone moves 0.17 m between decisions and can cross the goal ball
    // unseen.
    for (int i = 0; i < n; ++i) {
      DroneData& dr = d.drones[static_cast<size_t>(i)];
      if (dr.active && (d.goals[static_cast<size_t>(i)] - dr.state.pos).squaredNorm() <= goal_r2)
        dr.in_goal = true;
    }
  }

  const double ctrl_s = 1.0 / f.rates.decision_hz;
  const int od = m.obs_dim();
  for (int i = 0; i < n; ++i) {
    const auto u = static_cast<size_t>(i);
    if (!acting[u]) continue;
    DroneData& dr = d.drones[u];
    const double dist = (d.goals[u] - dr.state.pos).norm();
    const double r_trans = (dr.prev_dist - dist) + std::max(0.0, 2.0 - dist * dist);
    const double r_col = d.collided[u] ? rw.collision_penalty : 0.0;
    // Free space: every obstacle, arena face and other drone at least free_distance beyond the drone's
    // surface (their centres free_distance + 2 r apart for a drone).
    const bool shaping = rw.proximity_penalty > 0;
    const double cap = shaping ? std::max(rw.free_distance, rw.proximity_distance) : rw.free_distance;
    const double clear = surface_clearance(m, d, i, cap);
    const double r_free = (!d.collided[u] && clear >= rw.free_distance) ? rw.free_reward : 0.0;
    double r = rw.w_trans * r_trans + rw.w_col * r_col + rw.w_free * r_free;
    if (d.collided[u] && !dr.prev_collided) r -= rw.contact_penalty;
    if (shaping)
      r -= rw.proximity_penalty * std::max(0.0, 1.0 - std::max(0.0, clear) / rw.proximity_distance);
    dr.prev_collided = d.collided[u] != 0;
    d.r_trans[u] = r_trans;
    d.r_col[u] = r_col;
    d.r_free[u] = r_free;
    d.reward[u] = r;
    dr.stats.sum_r_trans += r_trans;
    dr.stats.sum_abs_r_col += std::fabs(r_col);
    dr.stats.sum_r_free += r_free;
    dr.stats.sum_reward += r;
    dr.stats.collision_steps += d.collided[u];
    // A contact in the step that would have arrived counts as a crash: the contact may have come first.
    if (d.collided[u] && !dr.stats.success && !dr.stats.crashed) {
      dr.stats.crashed = true;
      dr.stats.crashed_into_drone = d.drone_contact[u] != 0;
    }
    dr.prev_dist = dist;
    dr.prev_reward = r;
    if (dr.active && !dr.stats.success && (dr.in_goal || dist <= rw.goal_radius)) {
      dr.stats.success = true;
      dr.stats.time_to_goal = (d.step + 1) * ctrl_s;
      if (def.episode.on_arrival == ArrivalResponse::Terminate) {
        dr.active = false;
        d.terminated[u] = 1;
      }
    }
    double* h = d.action_history.data() + u * kActionHistory * kActionDim;
    std::memmove(h, h + kActionDim, sizeof(double) * (kActionHistory - 1) * kActionDim);
    for (int k = 0; k < kActionDim; ++k) h[(kActionHistory - 1) * kActionDim + k] = dr.prev_action[k];
    write_observation(m, d, i, d.obs.data() + u * static_cast<size_t>(od));
  }
  ++d.step;
  // The episode ends at the time limit or when no drone is still on its way (every drone arrived or
  // stopped); the drones still flying then (hovering at their goals, or out of time) are truncated.
  bool any_en_route = false;
  for (int i = 0; i < n; ++i) {
    const DroneData& dr = d.drones[static_cast<size_t>(i)];
    any_en_route = any_en_route || (dr.active && !dr.stats.success);
  }
  d.done = !any_en_route || d.step >= def.max_decision_steps();
  for (int i = 0; i < n; ++i)
    d.truncated[static_cast<size_t>(i)] = d.done && d.drones[static_cast<size_t>(i)].active ? 1 : 0;
  write_features(m, d);
  if (d.done) finish_metrics(m, d);
}

}  // namespace dtppo::sim
