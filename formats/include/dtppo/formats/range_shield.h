// The range shield: the onboard safety filter a blob may ask for (SPEC.md, "Range shield"), written once
// for every place that flies it: the simulator (double, sim/range_shield.h) and the runtime on the drone
// (float, dtppo_rt_shield). Header-only and freestanding: no allocation, no libm (sqrt is the IEEE
// instruction, correctly rounded on every target), so a float build gives the same bits on the host and
// on a Cortex-M.
//
// For every ray k with unit direction u_k and reading d_k, and every neighbour at distance |p| in
// direction n, the command v must satisfy a half-space constraint
//   v . u_k <= c(d_k - radius - obstacle_margin - lag max(0, v_0 . u_k))   (obstacles, arena faces)
//   v . n   <= v_n . n + c(|p| - 2 radius - drone_margin) / 2             (drones: each takes half)
// with c(s) = -a T + sqrt(a^2 T^2 + 2 a s) the largest speed from which the drone covers at most s
// metres when it holds the command for T (reaction_time) and then brakes at a (brake_accel); a gap
// already closed (s < 0) asks for s / T, i.e. backing away. v_0 is the drone's present velocity: the
// velocity loop lags a new command and overshoots it, so the distance it carries the drone before braking
// is taken off the gap. Between two neighbouring horizontal rays that both hit, the chord between the hit
// points adds one more constraint (a wall at an angle to both rays is nearer than either reading).
// Face lines (face_tolerance > 0): a ring ray's hit that lies on one line with two hits of its
// neighbours (within face_tolerance, seen from above) is on a flat face, and its constraint becomes the
// face's line instead of a wall square to the ray,
//   v . n <= c(dist - radius - obstacle_margin - lag max(0, v_0 . n))   (n, dist: the line's normal
//   and distance)
// Any line through a hit keeps the drone off that hit; the face's line is the one that does not brake a
// drone flying along the face (a corridor), where rays meeting the wall at a slant read short. A small
// tolerance keeps curved faces out: a tangent of a cylinder blocks the way past it.
// Circles (circle_tolerance > 0): a ring ray's hit on a circle through the hits of four consecutive ring
// rays (the fourth within circle_tolerance of the circle through the other three, the drone outside it,
// seen from above: a vertical cylinder) is held off the circle's nearest point,
//   v . n <= c(|o| - R - radius - obstacle_margin - lag max(0, v_0 . n))   (o, R: the circle's centre and
//   radius, n = o / |o|)
// the line that keeps the drone off the whole circle and leaves flight round it alone. The filtered command
// is the point nearest v that meets the constraints and the speed limit, by cyclic projection (at most
// `passes` passes over the half-spaces).
#pragma once

namespace dtppo::formats {

template <class Real>
struct RangeShieldParams {
  Real obstacle_margin;  // m kept beyond the radius from what a ray hits
  Real drone_margin;     // m kept beyond two radii from another drone
  Real brake_accel;      // m/s^2 the drone is assumed to brake at
  Real reaction_time;    // s the command is held before braking starts
  Real lag;              // s the present velocity is assumed to carry on
  int passes;            // cyclic projection passes, >= 1
  Real radius;           // m, the drone's collision radius
  Real range;            // m, a reading of `range` hit nothing
  Real speed_limit;      // m/s, the largest commanded speed
  int n_rays;            // readings of the range scan; the horizontal rays first
  const Real* ray_dirs;  // n_rays unit vectors, 3 each (world frame, as the scan was taken)
  // m; > 0: a ring ray's hit on a straight face (see range_shield) is held off that face's line instead
  // of a wall square to the ray; 0: every ray is a wall square to it.
  Real face_tolerance;
  // m; > 0: a ring ray's hit on a circle through four consecutive ring hits (within circle_tolerance,
  // seen from above: a vertical cylinder) is held off the circle's nearest point instead of a wall
  // square to the ray; 0: no circles.
  Real circle_tolerance;
};

// What the drone knows when it filters: its own scan and velocity, and its neighbours' relative
// positions and velocities (neighbour j's values at rel_pos + j * stride etc.; a neighbour whose
// `exists` value is <= 0 is skipped).
template <class Real>
struct RangeShieldInput {
  const Real* range_scan;  // n_rays readings
  const Real* velocity;    // 3
  int n_neighbours;
  int stride;  // Real values from one neighbour's fields to the next one's
  const Real* exists;
  const Real* rel_pos;  // neighbour - self, 3
  const Real* rel_vel;  // neighbour - self, 3
};

namespace shield_detail {
inline float root(float x) {
  return __builtin_sqrtf(x);
}
inline double root(double x) {
  return __builtin_sqrt(x);
}
template <class Real>
Real dot(const Real* a, const Real* b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
template <class Real>
struct HalfSpace {
  Real u[3];  // unit normal
  Real c;     // v . u <= c
};
}  // namespace shield_detail

template <class Real>
Real shield_stop_speed(const RangeShieldParams<Real>& p, Real gap) {
  const Real a = p.brake_accel, t = p.reaction_time;
  if (gap <= 0) return gap / t;
  return -a * t + shield_detail::root(a * a * t * t + 2 * a * gap);
}

// Filters the commanded velocity v (m/s, world frame, in/out). Never allocates.
template <class Real>
void range_shield(const RangeShieldParams<Real>& p, const RangeShieldInput<Real>& in, Real v[3]) {
  using shield_detail::dot;
  using shield_detail::root;
  constexpr int kMaxConstraints = 256;
  shield_detail::HalfSpace<Real> hs[kMaxConstraints];
  int m = 0;
  // How far the present velocity carries the drone along u before a new command takes hold.
  auto lag_distance = [&](const Real* u) {
    const Real along = dot(in.velocity, u);
    return p.lag * (along > 0 ? along : Real(0));
  };
  // The ring's rays (horizontal, or tilted less than 30 degrees) come first, evenly spaced
  // counter-clockwise, so ray k's neighbour is k + 1 (mod their count); they pair up only when they are
  // at most 60 degrees apart (6 or more rays).
  int h = 0;
  while (h < p.n_rays && p.ray_dirs[3 * h + 2] < Real(0.5) && p.ray_dirs[3 * h + 2] > Real(-0.5)) ++h;
  const bool ring = h >= 6;
  // Hit point of ring ray k seen from above (z = 0): on a vertical face, the face itself.
  auto hit_xy = [&](int k, Real out[3]) {
    const Real d = in.range_scan[k];
    out[0] = d * p.ray_dirs[3 * k];
    out[1] = d * p.ray_dirs[3 * k + 1];
    out[2] = 0;
    return d < p.range;
  };
  // The half-space that keeps the drone off the line through a along e (seen from above), or false when
  // the drone is on it.
  auto line_constraint = [&](const Real* a, const Real* e, shield_detail::HalfSpace<Real>& out) {
    const Real len = root(e[0] * e[0] + e[1] * e[1]);
    if (len <= Real(1e-9)) return false;
    Real n[3] = {-e[1] / len, e[0] / len, 0};
    Real dist = dot(n, a);
    if (dist < 0) {
      for (Real& x : n) x = -x;
      dist = -dist;
    }
    const Real gap = dist - p.radius - p.obstacle_margin - lag_distance(n);
    out = {{n[0], n[1], n[2]}, shield_stop_speed(p, gap)};
    return true;
  };
  // Distance (seen from above) of c from the line through a and b.
  auto off_line = [&](const Real* a, const Real* b, const Real* c) {
    const Real e[3] = {b[0] - a[0], b[1] - a[1], 0};
    const Real len = root(dot(e, e));
    if (len <= Real(1e-9)) return Real(1e30);
    const Real cross = e[0] * (c[1] - a[1]) - e[1] * (c[0] - a[0]);
    return (cross < 0 ? -cross : cross) / len;
  };
  // The half-space that keeps the drone off a circle through the hits of four consecutive ring rays, one
  // of them k, or false when no such circle (within circle_tolerance) has the drone outside it.
  auto circle_constraint = [&](int k, shield_detail::HalfSpace<Real>& out) {
    for (int first = k - 3; first <= k; ++first) {
      Real w[4][3];
      bool hits = true;
      for (int j = 0; j < 4 && hits; ++j) hits = hit_xy((first + j + 2 * h) % h, w[j]);
      if (!hits) continue;
      // Circumcentre of w0, w1, w3 (relative to w0), then w2 must lie on that circle.
      const Real bx = w[1][0] - w[0][0], by = w[1][1] - w[0][1];
      const Real cx = w[3][0] - w[0][0], cy = w[3][1] - w[0][1];
      const Real det = 2 * (bx * cy - by * cx);
      if (det < Real(1e-6) && det > Real(-1e-6)) continue;  // in line: a face, not a circle
      const Real b2 = bx * bx + by * by, c2 = cx * cx + cy * cy;
      const Real ox = (cy * b2 - by * c2) / det, oy = (bx * c2 - cx * b2) / det;
      const Real radius = root(ox * ox + oy * oy);
      const Real centre[3] = {w[0][0] + ox, w[0][1] + oy, 0};
      const Real dx = w[2][0] - centre[0], dy = w[2][1] - centre[1];
      const Real off = root(dx * dx + dy * dy) - radius;
      if (off > p.circle_tolerance || off < -p.circle_tolerance || radius > p.range) continue;
      const Real dist = root(dot(centre, centre));
      if (dist <= radius) continue;  // the drone inside: hits around it, not a cylinder in front of it
      const Real n[3] = {centre[0] / dist, centre[1] / dist, 0};
      out = {{n[0], n[1], n[2]},
             shield_stop_speed(p, dist - radius - p.radius - p.obstacle_margin - lag_distance(n))};
      return true;
    }
    return false;
  };
  for (int k = 0; k < p.n_rays && m < kMaxConstraints; ++k) {
    const Real* u = p.ray_dirs + 3 * k;
    // A ring ray whose hit lies on one line with two more hits of its neighbours (within face_tolerance)
    // is on a straight face: the face's line holds the drone off, so flying along a wall (a corridor)
    // is not braked by the rays that meet it at a slant. Any line through the hit keeps the drone off
    // the hit point itself; three collinear hits say the surface around it lies on that line too.
    if (ring && k < h && p.face_tolerance > 0) {
      Real a[3], b[3], c[3];
      const int km1 = (k + h - 1) % h, km2 = (k + h - 2) % h, kp1 = (k + 1) % h, kp2 = (k + 2) % h;
      // The face's direction at the hit: from the hits on both sides, else from the two on one side
      // (the end of a face).
      const int pairs[3][2] = {{km1, kp1}, {kp1, kp2}, {km1, km2}};
      bool face = false;
      if (hit_xy(k, a)) {
        for (const auto& pr : pairs) {
          if (!hit_xy(pr[0], b) || !hit_xy(pr[1], c)) continue;
          const bool both_sides = pr[0] == km1 && pr[1] == kp1;
          if ((both_sides ? off_line(b, c, a) : off_line(a, b, c)) > p.face_tolerance) continue;
          const Real e[2] = {both_sides ? c[0] - b[0] : b[0] - a[0], both_sides ? c[1] - b[1] : b[1] - a[1]};
          face = line_constraint(a, e, hs[m]);
          if (face) break;
        }
      }
      if (face) {
        ++m;
        continue;
      }
    }
    // A ring ray whose hit lies on a circle through four consecutive ring hits (a vertical cylinder seen
    // from above) is held off the circle's nearest point: the line there keeps the drone off every point
    // of the circle, and it does not brake a drone flying round the cylinder.
    if (ring && k < h && p.circle_tolerance > 0 && circle_constraint(k, hs[m])) {
      ++m;
      continue;
    }
    const Real gap = in.range_scan[k] - p.radius - p.obstacle_margin;
    hs[m++] = {{u[0], u[1], u[2]}, shield_stop_speed(p, gap - lag_distance(u))};
  }
  // Between two neighbouring ring rays that both hit, the chord between the hit points seen from above
  // (the wall itself for a vertical one).
  for (int k = 0; ring && k < h && m < kMaxConstraints; ++k) {
    const Real* u = p.ray_dirs + 3 * k;
    const int next = (k + 1) % h;
    const Real da = in.range_scan[k], db = in.range_scan[next];
    if (da >= p.range || db >= p.range) continue;
    const Real* w = p.ray_dirs + 3 * next;
    const Real a[3] = {da * u[0], da * u[1], 0}, b[3] = {db * w[0], db * w[1], 0};
    const Real e[3] = {b[0] - a[0], b[1] - a[1], 0};
    const Real len2 = dot(e, e);
    if (len2 <= Real(1e-12)) continue;
    const Real t = -dot(a, e) / len2;
    if (t <= 0 || t >= 1) continue;  // nearest at an end: the ray's own constraint covers it
    const Real q[3] = {a[0] + t * e[0], a[1] + t * e[1], 0};
    const Real dist = root(dot(q, q));
    if (dist <= Real(1e-9)) continue;
    const Real n[3] = {q[0] / dist, q[1] / dist, 0};
    hs[m++] = {{n[0], n[1], n[2]},
               shield_stop_speed(p, dist - p.radius - p.obstacle_margin - lag_distance(n))};
  }
  for (int j = 0; j < in.n_neighbours && m < kMaxConstraints; ++j) {
    if (in.exists[j * in.stride] <= 0) continue;
    const Real* q = in.rel_pos + j * in.stride;
    const Real dist = root(dot(q, q));
    if (dist <= Real(1e-9)) continue;
    const Real n[3] = {q[0] / dist, q[1] / dist, q[2] / dist};
    // The neighbour's own velocity = its relative velocity + ours.
    const Real* w = in.rel_vel + j * in.stride;
    const Real* own = in.velocity;
    const Real vn[3] = {w[0] + own[0], w[1] + own[1], w[2] + own[2]};
    const Real gap = dist - 2 * p.radius - p.drone_margin;
    hs[m++] = {{n[0], n[1], n[2]}, dot(vn, n) + Real(0.5) * shield_stop_speed(p, gap)};
  }
  for (int pass = 0; pass < p.passes; ++pass) {
    bool moved = false;
    for (int i = 0; i < m; ++i) {
      const Real excess = dot(v, hs[i].u) - hs[i].c;
      if (excess <= 0) continue;
      for (int a = 0; a < 3; ++a) v[a] -= excess * hs[i].u[a];
      moved = true;
    }
    const Real speed = root(dot(v, v));
    if (speed > p.speed_limit) {
      for (int a = 0; a < 3; ++a) v[a] *= p.speed_limit / speed;
      moved = true;
    }
    if (!moved) break;
  }
}

}  // namespace dtppo::formats
