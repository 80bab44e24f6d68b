#include "sim/planner.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <queue>
#include <stdexcept>
#include <string>
#include <utility>

namespace dtppo::sim {
namespace {

void require(bool ok, const char* field, const char* what) {
  if (!ok) throw std::invalid_argument(std::string("planner.") + field + " " + what);
}

// Point at arc length s on the path (clamped to its ends), and the index of its segment.
Eigen::Vector3d point_at(const PlannedPath& p, double s, std::size_t* seg = nullptr) {
  const auto& P = p.points;
  if (P.size() == 1 || s <= 0) {
    if (seg) *seg = 0;
    return P.front();
  }
  if (s >= p.s.back()) {
    if (seg) *seg = P.size() - 2;
    return P.back();
  }
  const std::size_t k =
      static_cast<std::size_t>(std::upper_bound(p.s.begin(), p.s.end(), s) - p.s.begin()) - 1;
  if (seg) *seg = k;
  const double len = p.s[k + 1] - p.s[k];
  const double t = len > 0 ? (s - p.s[k]) / len : 0;
  return P[k] + t * (P[k + 1] - P[k]);
}

}  // namespace

void validate(const PlannerDef& d) {
  require(d.voxel >= 0.02 && d.voxel <= 0.5, "voxel", "must be in [0.02, 0.5] m");
  require(d.margin >= 0, "margin", "must be >= 0");
  require(d.preferred_clearance > 0, "preferred_clearance", "must be > 0");
  require(d.clearance_weight >= 0, "clearance_weight", "must be >= 0");
  require(d.avoid_radius >= 0, "avoid_radius", "must be >= 0");
  require(d.avoid_weight >= 0, "avoid_weight", "must be >= 0");
  require(d.shortcut_slack >= 0, "shortcut_slack", "must be >= 0");
  require(d.lookahead > 0, "lookahead", "must be > 0");
  require(d.corner_angle >= 0 && d.corner_reach >= 0, "corner_angle", "must be >= 0");
  require(d.cross_track_gain >= 0, "cross_track_gain", "must be >= 0");
  require(d.max_accel > 0, "max_accel", "must be > 0");
  require(d.corner_speed > 0, "corner_speed", "must be > 0");
  require(d.tight_speed > 0, "tight_speed", "must be > 0");
  require(d.tight_clearance >= 0, "tight_clearance", "must be >= 0");
  require(d.goal_gain > 0, "goal_gain", "must be > 0");
  require(d.safety_margin >= 0, "safety_margin", "must be >= 0");
  require(d.safety_horizon >= 0 && d.safety_horizon <= 10, "safety_horizon", "must be in [0, 10]");
  require(d.yield_clearance >= 0, "yield_clearance", "must be >= 0");
  require(d.yield_stop >= 0, "yield_stop", "must be >= 0");
  require(d.drone_horizon >= 0 && d.drone_horizon <= 10, "drone_horizon", "must be in [0, 10] s");
  require(d.drone_margin >= 0, "drone_margin", "must be >= 0");
}

Planner::Planner(const PlannerDef& def, const Map& map, const CollisionWorld& world)
    : def_(def), world_(world), inflated_(map.def.drone_radius + def.margin) {
  validate(def);
  grid_ = build_occupancy_grid(map, def.voxel, inflated_, std::max(inflated_, def.preferred_clearance));
}

bool Planner::segment_clear(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double required) const {
  const Eigen::Vector3d d = b - a;
  const double len = d.norm();
  const double cap = required + 1.0;
  double t = 0;
  while (true) {
    const Eigen::Vector3d p = len > 0 ? Eigen::Vector3d(a + (std::min(t, len) / len) * d) : a;
    const double c = world_.clearance(p, cap);
    if (c < required) return false;
    if (t >= len) return true;
    // The distance field is 1-Lipschitz: nothing closer than required within c - required of p.
    t += std::max(c - required, kSegmentStep);
  }
}

long Planner::snap(const Eigen::Vector3d& p) const {
  const OccupancyGrid& g = grid_;
  const long v = g.nearest(p);
  if (v < 0) return -1;
  if (!g.blocked(v)) return v;
  int i, j, k;
  g.coords(v, &i, &j, &k);
  long best = -1;
  double best_c = -1;
  for (int dk = -2; dk <= 2; ++dk)
    for (int dj = -2; dj <= 2; ++dj)
      for (int di = -2; di <= 2; ++di) {
        if (!g.inside(i + di, j + dj, k + dk)) continue;
        const long w = g.index(i + di, j + dj, k + dk);
        const double c = g.clearance[static_cast<std::size_t>(w)];
        if (!g.blocked(w) && c > best_c && segment_clear(p, g.centre(w), inflated_ - 0.5 * g.hx)) {
          best = w;
          best_c = c;
        }
      }
  return best;
}

double Planner::preferred() const {
  return std::max(def_.preferred_clearance, inflated_ + 1e-9);
}

double Planner::clearance_penalty(long v) const {
  const double c = grid_.clearance[static_cast<std::size_t>(v)];
  const double pref = preferred();
  return def_.clearance_weight * std::max(0.0, (pref - c) / (pref - inflated_));
}

template <class F>
void Planner::for_each_move(long v, F&& f) const {
  const OccupancyGrid& g = grid_;
  int i, j, k;
  g.coords(v, &i, &j, &k);
  for (int dk = -1; dk <= 1; ++dk)
    for (int dj = -1; dj <= 1; ++dj)
      for (int di = -1; di <= 1; ++di) {
        if (!di && !dj && !dk) continue;
        if (!g.inside(i + di, j + dj, k + dk)) continue;
        const long w = g.index(i + di, j + dj, k + dk);
        if (g.blocked(w)) continue;
        bool ok = true;
        for (int c = 1; c < 7 && ok; ++c) {
          const int a = (c & 1) * di, b = ((c >> 1) & 1) * dj, e = ((c >> 2) & 1) * dk;
          if ((a || !di) && (b || !dj) && (e || !dk)) continue;  // w itself or a repeat of v
          ok = !g.blocked(g.index(i + a, j + b, k + e));
        }
        if (!ok) continue;
        f(w, std::sqrt(di * di * g.hx * g.hx + dj * dj * g.hy * g.hy + dk * dk * g.hz * g.hz));
      }
}

GoalField Planner::goal_field(const Eigen::Vector3d& goal) const {
  GoalField out;
  out.goal = goal;
  const OccupancyGrid& g = grid_;
  const long s1 = snap(goal);
  if (s1 < 0) return out;
  out.goal_node = s1;
  const long N = g.nodes();
  std::vector<double> cost(static_cast<std::size_t>(N), std::numeric_limits<double>::infinity());
  out.next.assign(static_cast<std::size_t>(N), -1);
  using Item = std::pair<double, long>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> open;
  cost[static_cast<std::size_t>(s1)] = 0;
  open.push({0.0, s1});
  // Dijkstra from the goal with plan()'s edge costs (symmetric), so next[] walks plan()'s cheapest
  // static route from every node.
  while (!open.empty()) {
    const auto [c0, v] = open.top();
    open.pop();
    if (c0 > cost[static_cast<std::size_t>(v)]) continue;
    const double pv = clearance_penalty(v);
    for_each_move(v, [&](long w, double len) {
      const double c = c0 + len * (1 + 0.5 * (pv + clearance_penalty(w)));
      if (c < cost[static_cast<std::size_t>(w)]) {
        cost[static_cast<std::size_t>(w)] = c;
        out.next[static_cast<std::size_t>(w)] = static_cast<std::int32_t>(v);
        open.push({c, w});
      }
    });
  }
  return out;
}

Eigen::Vector3d field_velocity(const Planner& planner, const GoalField& field, const Eigen::Vector3d& pos,
                               double lookahead, double goal_gain, double speed_limit, bool* ok) {
  *ok = false;
  if (field.goal_node < 0) return Eigen::Vector3d::Zero();
  const OccupancyGrid& g = planner.grid();
  const long v0 = planner.snap(pos);
  if (v0 < 0 || (v0 != field.goal_node && field.next[static_cast<std::size_t>(v0)] < 0))
    return Eigen::Vector3d::Zero();
  *ok = true;
  // Walk the field from the drone's node for `lookahead` metres; the goal within reach means the final
  // approach (P-controlled at the goal itself).
  long v = v0;
  double walked = (g.centre(v) - pos).norm();
  while (v != field.goal_node && walked < lookahead) {
    const long w = field.next[static_cast<std::size_t>(v)];
    walked += (g.centre(w) - g.centre(v)).norm();
    v = w;
  }
  const Eigen::Vector3d to_goal = field.goal - pos;
  if (v == field.goal_node && (g.centre(v) - pos).norm() <= lookahead + 1e-9) {
    Eigen::Vector3d u = goal_gain * to_goal;
    if (u.norm() > speed_limit) u *= speed_limit / u.norm();
    return u;
  }
  const Eigen::Vector3d d = g.centre(v) - pos;
  const double n = d.norm();
  return n > 1e-9 ? Eigen::Vector3d(speed_limit * d / n) : Eigen::Vector3d::Zero();
}

PlannedPath Planner::plan(const Eigen::Vector3d& start, const Eigen::Vector3d& goal,
                          const Avoid& avoid) const {
  PlannedPath out;
  out.inflated = inflated_;
  const OccupancyGrid& g = grid_;
  const long s0 = snap(start), s1 = snap(goal);
  if (s0 < 0 || s1 < 0) return out;

  const double pref = preferred();
  // Soft costs of the other drones, rasterised: avoid_weight within avoid_radius of their points and
  // of the routes planned before.
  const long N = g.nodes();
  std::vector<float> extra;
  if (def_.avoid_weight > 0 && def_.avoid_radius > 0 && (!avoid.points.empty() || !avoid.routes.empty())) {
    extra.assign(static_cast<std::size_t>(N), 0.0f);
    const double R = def_.avoid_radius;
    auto mark = [&](const Eigen::Vector3d& p) {
      const int i0 = std::max(0, static_cast<int>(std::floor((p[0] - R) / g.hx))),
                i1 = std::min(g.nx, static_cast<int>(std::ceil((p[0] + R) / g.hx)));
      const int j0 = std::max(0, static_cast<int>(std::floor((p[1] - R) / g.hy))),
                j1 = std::min(g.ny, static_cast<int>(std::ceil((p[1] + R) / g.hy)));
      const int k0 = std::max(0, static_cast<int>(std::floor((p[2] - R) / g.hz))),
                k1 = std::min(g.nz, static_cast<int>(std::ceil((p[2] + R) / g.hz)));
      for (int k = k0; k <= k1; ++k)
        for (int j = j0; j <= j1; ++j)
          for (int i = i0; i <= i1; ++i)
            if ((Eigen::Vector3d(i * g.hx, j * g.hy, k * g.hz) - p).squaredNorm() < R * R)
              extra[static_cast<std::size_t>(g.index(i, j, k))] = static_cast<float>(def_.avoid_weight);
    };
    for (const auto& p : avoid.points) mark(p);
    const double step = 0.5 * std::min({g.hx, g.hy, g.hz});
    for (const auto* r : avoid.routes)
      for (std::size_t k = 0; k + 1 < r->size(); ++k) {
        const Eigen::Vector3d a = (*r)[k], d = (*r)[k + 1] - a;
        const int n = std::max(1, static_cast<int>(std::ceil(d.norm() / step)));
        for (int m = 0; m <= n; ++m) mark(a + (static_cast<double>(m) / n) * d);
      }
  }
  auto extra_at = [&](long v) {
    return extra.empty() ? 0.0 : static_cast<double>(extra[static_cast<std::size_t>(v)]);
  };
  auto penalty = [&](long v) { return clearance_penalty(v) + extra_at(v); };
  // A* over for_each_move, Euclidean heuristic (every metre costs at least 1).
  std::vector<double> cost(static_cast<std::size_t>(N), std::numeric_limits<double>::infinity());
  std::vector<std::int32_t> parent(static_cast<std::size_t>(N), -1);
  std::vector<std::uint8_t> closed(static_cast<std::size_t>(N), 0);
  using Item = std::pair<double, long>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> open;
  const Eigen::Vector3d target = g.centre(s1);
  auto h = [&](long v) { return (g.centre(v) - target).norm(); };
  cost[static_cast<std::size_t>(s0)] = 0;
  open.push({h(s0), s0});
  while (!open.empty()) {
    const long v = open.top().second;
    open.pop();
    if (closed[static_cast<std::size_t>(v)]) continue;
    closed[static_cast<std::size_t>(v)] = 1;
    if (v == s1) break;
    const double pv = penalty(v);
    for_each_move(v, [&](long w, double len) {
      if (closed[static_cast<std::size_t>(w)]) return;
      const double c = cost[static_cast<std::size_t>(v)] + len * (1 + 0.5 * (pv + penalty(w)));
      if (c < cost[static_cast<std::size_t>(w)]) {
        cost[static_cast<std::size_t>(w)] = c;
        parent[static_cast<std::size_t>(w)] = static_cast<std::int32_t>(v);
        open.push({c + h(w), w});
      }
    });
  }
  if (!closed[static_cast<std::size_t>(s1)]) return out;

  // Route: start, the grid nodes, goal; with the clearance each point has.
  std::vector<long> nodes;
  for (long v = s1; v >= 0; v = parent[static_cast<std::size_t>(v)]) nodes.push_back(v);
  std::reverse(nodes.begin(), nodes.end());
  std::vector<Eigen::Vector3d> route;
  std::vector<double> clr, ext;
  route.push_back(start);
  clr.push_back(world_.clearance(start, pref));
  ext.push_back(extra_at(s0));
  for (long v : nodes) {
    const Eigen::Vector3d c = g.centre(v);
    if ((c - route.back()).squaredNorm() < 1e-18) continue;
    route.push_back(c);
    clr.push_back(g.clearance[static_cast<std::size_t>(v)]);
    ext.push_back(extra_at(v));
  }
  if ((goal - route.back()).squaredNorm() > 1e-18) {
    route.push_back(goal);
    clr.push_back(world_.clearance(goal, pref));
    ext.push_back(extra_at(s1));
  }
  // The largest soft cost a straight segment passes (sampled at the nodes nearest to it).
  auto segment_extra = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    if (extra.empty()) return 0.0;
    const double step = 0.5 * std::min({g.hx, g.hy, g.hz});
    const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / step)));
    double m = 0;
    for (int k = 0; k <= n; ++k) {
      const long v = g.nearest(a + (static_cast<double>(k) / n) * (b - a));
      if (v >= 0) m = std::max(m, extra_at(v));
    }
    return m;
  };
  out.grid_route = route;

  // Shortcuts (greedy, farthest visible point first along the route): a segment may replace a stretch
  // of route when it keeps the clearance that stretch had (capped at the preferred clearance, less the
  // slack, at least the inflated radius plus the sampling allowance).
  const double floor_req = inflated_ + 0.5 * kSegmentStep;
  out.points.push_back(route.front());
  std::size_t a = 0;
  while (a + 1 < route.size()) {
    std::size_t best = a + 1;
    double minc = std::min(clr[a], clr[a + 1]), maxe = std::max(ext[a], ext[a + 1]);
    for (std::size_t j = a + 2; j < route.size(); ++j) {
      minc = std::min(minc, clr[j]);
      maxe = std::max(maxe, ext[j]);
      const double req = std::max(floor_req, std::min(pref, minc) - def_.shortcut_slack);
      if (!segment_clear(route[a], route[j], req) || segment_extra(route[a], route[j]) > maxe) break;
      best = j;
    }
    out.points.push_back(route[best]);
    a = best;
  }
  out.s.assign(out.points.size(), 0.0);
  for (std::size_t k = 1; k < out.points.size(); ++k)
    out.s[k] = out.s[k - 1] + (out.points[k] - out.points[k - 1]).norm();
  out.found = true;
  return out;
}

Eigen::Vector3d follow(const PlannerDef& def, const CollisionWorld& world, const PlannedPath& path,
                       FollowState& st, const Eigen::Vector3d& pos, const OtherDrone* others, int n_others,
                       double speed_limit, double dt) {
  if (!path.found || path.points.empty()) return Eigen::Vector3d::Zero();
  const auto& P = path.points;
  const Eigen::Vector3d& goal = P.back();
  const double L = path.length();
  const double a = def.max_accel;
  // Braking speed over distance D with a reaction delay of one decision: v dt + v^2 / 2a = D.
  auto brake = [&](double D) { return D <= 0 ? 0.0 : -a * dt + std::sqrt(a * a * dt * dt + 2 * a * D); };

  // Project onto the path near the last progress (from 0.5 m behind to 1.5 m ahead).
  double best_d2 = std::numeric_limits<double>::infinity(), best_s = st.s;
  Eigen::Vector3d tangent = Eigen::Vector3d::UnitX();
  for (std::size_t k = 0; k + 1 < P.size(); ++k) {
    if (path.s[k + 1] < st.s - 0.5 || path.s[k] > st.s + 1.5) continue;
    const Eigen::Vector3d d = P[k + 1] - P[k];
    const double len2 = d.squaredNorm();
    const double t = len2 > 0 ? std::clamp((pos - P[k]).dot(d) / len2, 0.0, 1.0) : 0.0;
    const double d2 = (P[k] + t * d - pos).squaredNorm();
    if (d2 < best_d2) {
      best_d2 = d2;
      best_s = path.s[k] + t * std::sqrt(len2);
      if (len2 > 0) tangent = d / std::sqrt(len2);
    }
  }
  st.s = best_s;
  const double remaining = L - st.s;
  const Eigen::Vector3d to_goal = goal - pos;

  // Final approach (or a one-point path): fly at the goal, P-controlled, braking.
  if (P.size() < 2 || remaining < def.lookahead) {
    Eigen::Vector3d v = def.goal_gain * to_goal;
    const double cap = std::min(speed_limit, brake(to_goal.norm()) + 0.05);
    if (v.norm() > cap) v *= cap / v.norm();
    return v;
  }

  // Direction: at the carrot lookahead ahead, plus a pull back onto the path.
  // The carrot does not pass the next turn sharper than corner_angle while the drone is still more
  // than corner_reach before it: pure pursuit would cut the corner, and inner corners are where the
  // obstacles are.
  double s_carrot = st.s + def.lookahead;
  for (std::size_t k = 1; k + 1 < P.size(); ++k) {
    if (path.s[k] <= st.s + def.corner_reach) continue;
    if (path.s[k] >= s_carrot) break;
    const Eigen::Vector3d u = (P[k] - P[k - 1]).normalized(), w = (P[k + 1] - P[k]).normalized();
    if (u.dot(w) < std::cos(def.corner_angle)) {
      s_carrot = path.s[k];
      break;
    }
  }
  const Eigen::Vector3d carrot = point_at(path, s_carrot);
  Eigen::Vector3d dir = carrot - pos;
  if (dir.norm() < 1e-9) dir = tangent;
  dir.normalize();

  // Speed.
  double v = speed_limit;
  v = std::min(v, brake(remaining) + 0.05);
  const double horizon = speed_limit * dt + speed_limit * speed_limit / (2 * a) + def.lookahead;
  for (std::size_t k = 1; k + 1 < P.size(); ++k) {
    if (path.s[k] < st.s - 1e-9) continue;
    if (path.s[k] > st.s + horizon) break;
    const Eigen::Vector3d u = (P[k] - P[k - 1]).normalized(), w = (P[k + 1] - P[k]).normalized();
    const double ang = std::acos(std::clamp(u.dot(w), -1.0, 1.0));
    const double vc = speed_limit - (speed_limit - std::min(def.corner_speed, speed_limit)) *
                                        std::min(1.0, ang / (0.5 * M_PI));
    v = std::min(v, std::sqrt(vc * vc + brake(path.s[k] - st.s) * brake(path.s[k] - st.s)));
  }
  // Tight spots: the lowest clearance of the path from here to as far as the drone could get before
  // stopping sets the speed (tight_speed at the inflated radius, full speed at tight_clearance).
  if (def.tight_clearance > path.inflated) {
    const double ts = std::min(def.tight_speed, speed_limit);
    const double reach = std::min(remaining, speed_limit * dt + speed_limit * speed_limit / (2 * a));
    double c = world.clearance(pos, def.tight_clearance);
    for (double ds = 0.05; ds <= reach; ds += 0.05)
      c = std::min(c, world.clearance(point_at(path, st.s + ds), def.tight_clearance));
    const double f = std::clamp((c - path.inflated) / (def.tight_clearance - path.inflated), 0.0, 1.0);
    v = std::min(v, ts + (speed_limit - ts) * f);
  }
  // Yielding: brake to stop yield_stop before the first point of the path ahead (as far as the drone
  // could get before stopping) that comes within yield_clearance of a drone it yields to.
  if (n_others > 0) {
    const double reach = speed_limit * dt + speed_limit * speed_limit / (2 * a) + def.yield_stop;
    const double yc2 = def.yield_clearance * def.yield_clearance;
    for (int n = 0; n < n_others; ++n) {
      if (!others[n].yield_to) continue;
      const Eigen::Vector3d& q = others[n].pos;
      if ((q - pos).squaredNorm() > (reach + def.yield_clearance) * (reach + def.yield_clearance)) continue;
      double blocked = -1;  // arc length ahead of st.s
      if ((q - pos).squaredNorm() < yc2) blocked = 0;
      for (std::size_t k = 0; k + 1 < P.size() && blocked < 0; ++k) {
        if (path.s[k + 1] <= st.s) continue;
        if (path.s[k] > st.s + reach) break;
        // Closest point of q on the part of segment k ahead of st.s.
        const Eigen::Vector3d d = P[k + 1] - P[k];
        const double len = path.s[k + 1] - path.s[k];
        if (len <= 0) continue;
        const double t0 = std::max(0.0, (st.s - path.s[k]) / len);
        const double t = std::clamp((q - P[k]).dot(d) / (len * len), t0, 1.0);
        const Eigen::Vector3d c = P[k] + t * d;
        const double e2 = (q - c).squaredNorm();
        if (e2 >= yc2) continue;
        // Back off to where the path enters the clearance ball around q.
        const double back = std::sqrt(yc2 - e2);
        blocked = std::max(0.0, path.s[k] + t * len - back - st.s);
      }
      if (blocked >= 0) v = std::min(v, brake(blocked - def.yield_stop));
    }
  }
  Eigen::Vector3d cmd = v * dir;
  // Cross-track correction, scaled with the speed (a stopped drone stays stopped).
  const Eigen::Vector3d closest = point_at(path, st.s);
  Eigen::Vector3d e = closest - pos;
  e -= e.dot(tangent) * tangent;
  cmd += def.cross_track_gain * e * (speed_limit > 0 ? std::min(1.0, v / speed_limit + 0.2) : 0.0);
  const double n = cmd.norm();
  if (n > speed_limit) cmd *= speed_limit / n;
  return cmd;
}

Eigen::Vector3d follow_safe(const PlannerDef& def, const FlightDef& flight, const CollisionWorld& world,
                            const PlannedPath& path, FollowState& st, const QuadState& s,
                            const DslPidState& c, const OtherDrone* others, int n_others) {
  const double dt = 1.0 / flight.rates.decision_hz;
  const double vmax = flight.speed_limit;
  const Eigen::Vector3d v0 = follow(def, world, path, st, s.pos, others, n_others, vmax, dt);
  if (def.safety_horizon <= 0) return v0;
  const double need = flight.drone.collision_radius + def.safety_margin;
  const int per = flight.rates.ctrl_per_decision();
  // Min clearance of the flight that holds `cmd` for one decision, then follows the path.
  auto predict = [&](const Eigen::Vector3d& cmd) {
    QuadState q = s;
    DslPidState k = c;
    FollowState f = st;
    double a[4], rpm[4], minc = std::numeric_limits<double>::infinity();
    velocity_to_action(cmd, vmax, flight.action_mapping, a);
    for (int d = 0; d < def.safety_horizon && minc >= need; ++d) {
      if (d > 0)
        velocity_to_action(follow(def, world, path, f, q.pos, others, n_others, vmax, dt), vmax,
                           flight.action_mapping, a);
      for (int m = 0; m < per; ++m) {
        control_step(flight, a, q, k, rpm);
        minc = std::min(minc, world.clearance(q.pos, need + 0.01));
      }
    }
    return minc;
  };
  // Closest approach to another drone within drone_horizon, as a clearance comparable with `need`
  // (>= need: the centres stay 2 radius + drone_margin apart). Every drone dodges every other, the one
  // of priority too: measured with the teacher, that crashed fewer flights than leaving it to the
  // drones that yield.
  const bool dodge = def.drone_horizon > 0;
  const double drone_offset = flight.drone.collision_radius + def.drone_margin - def.safety_margin;
  auto drone_clearance = [&](const Eigen::Vector3d& cmd) {
    double m = std::numeric_limits<double>::infinity();
    if (!dodge) return m;
    for (int n = 0; n < n_others; ++n) {
      const Eigen::Vector3d dp = others[n].pos - s.pos, dv = others[n].vel - cmd;
      const double dv2 = dv.squaredNorm();
      const double t = dv2 > 1e-12 ? std::clamp(-dp.dot(dv) / dv2, 0.0, def.drone_horizon) : 0.0;
      m = std::min(m, (dp + t * dv).norm() - drone_offset);
    }
    return m;
  };
  static constexpr double kScales[] = {1.0, 0.7, 0.45, 0.2, 0.0};
  Eigen::Vector3d best = Eigen::Vector3d::Zero();
  double best_c = -std::numeric_limits<double>::infinity();
  auto consider = [&](const Eigen::Vector3d& cmd) {
    const double m = std::min(drone_clearance(cmd), predict(cmd));
    if (m > best_c) {
      best_c = m;
      best = cmd;
    }
    return m >= need;
  };
  for (double k : kScales)
    if (consider(k * v0)) return best;
  if (dodge) {
    // Sidesteps: the path direction (or, when stopped, the direction away from the nearest drone)
    // turned in the horizontal plane, then straight up and down.
    Eigen::Vector3d dir = v0;
    if (dir.head<2>().norm() < 1e-6) {
      double nearest = std::numeric_limits<double>::infinity();
      for (int n = 0; n < n_others; ++n)
        if ((others[n].pos - s.pos).norm() < nearest) {
          nearest = (others[n].pos - s.pos).norm();
          dir = s.pos - others[n].pos;
        }
    }
    dir[2] = 0;
    if (dir.norm() > 1e-6) {
      dir.normalize();
      static constexpr double kTurns[] = {0.785, -0.785, 1.571, -1.571, 2.356, -2.356, 3.142};
      for (double speed : {0.6, 0.3})
        for (double a : kTurns) {
          const Eigen::Vector3d side(std::cos(a) * dir[0] - std::sin(a) * dir[1],
                                     std::sin(a) * dir[0] + std::cos(a) * dir[1], 0.0);
          if (consider(std::min(speed, vmax) * side)) return best;
        }
    }
    for (double up : {0.3, -0.3})
      if (consider(Eigen::Vector3d(0, 0, std::min(up, vmax)))) return best;
  }
  // Nothing keeps the margin: recover, back towards the path or up the clearance gradient, slowly.
  const Eigen::Vector3d back = point_at(path, st.s) - s.pos;
  const double h = 0.01, cap = need + 0.2;
  Eigen::Vector3d grad;
  for (int k = 0; k < 3; ++k) {
    Eigen::Vector3d e = Eigen::Vector3d::Zero();
    e[k] = h;
    grad[k] = world.clearance(s.pos + e, cap) - world.clearance(s.pos - e, cap);
  }
  for (double speed : {0.3, 0.15}) {
    const double sp = std::min(speed, vmax);
    if (back.norm() > 1e-6 && consider(sp * back.normalized())) return best;
    if (grad.norm() > 1e-9 && consider(sp * grad.normalized())) return best;
  }
  return best;
}

int other_drones(const EnvData& d, int self, YieldRule rule, OtherDrone* out) {
  const auto togo = [&d](int j) {
    return (d.goals[static_cast<std::size_t>(j)] - d.drones[static_cast<std::size_t>(j)].state.pos).norm();
  };
  const double mine = togo(self);
  int k = 0;
  for (int j = 0; j < static_cast<int>(d.drones.size()); ++j) {
    const DroneData& o = d.drones[static_cast<std::size_t>(j)];
    if (j == self || !o.active) continue;
    out[k].pos = o.state.pos;
    out[k].vel = o.state.vel;
    bool yield = o.stats.success;
    if (rule == YieldRule::ByIndex) yield = yield || j < self;
    if (rule == YieldRule::NearerGoal) {
      const double theirs = togo(j);
      yield = yield || theirs < mine || (theirs == mine && j < self);
    }
    out[k].yield_to = yield;
    ++k;
  }
  return k;
}

double distance_to_path(const PlannedPath& path, const Eigen::Vector3d& pos) {
  const auto& P = path.points;
  if (!path.found || P.empty()) return std::numeric_limits<double>::infinity();
  double best = (P[0] - pos).norm();
  for (std::size_t k = 1; k < P.size(); ++k) {
    const Eigen::Vector3d ab = P[k] - P[k - 1];
    const double len2 = ab.squaredNorm();
    const double t = len2 > 0 ? std::clamp((pos - P[k - 1]).dot(ab) / len2, 0.0, 1.0) : 0.0;
    best = std::min(best, (P[k - 1] + t * ab - pos).norm());
  }
  return best;
}

}  // namespace dtppo::sim
