#include "sim/map_generator.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "sim/path_check.h"
#include "sim/rng.h"

namespace dtppo::sim {
namespace {

// Cell geometry shared by every recipe of a map.
struct Grid {
  int nx, ny;
  double cx, cy, height;
  double hx_max, hy_max;  // largest half footprint that keeps the corridor free
};

// The random choices for one cell. realise() turns them into an Obstacle;
// `k` grows every fraction (saturating at 1) and `s` shrinks the whole shape, so
// the volume is monotone in both and bisection can hit a density exactly.
struct Recipe {
  ShapeKind kind = ShapeKind::Box;
  bool pillar = true;     // floor to ceiling (scenes I, II)
  bool floating = false;  // scene III floating block / sphere
  double ux = 1, uy = 1, uz = 1;
  double jx = .5, jy = .5, jz = .5;
  int ci = 0, cj = 0;
};

Obstacle realise(const Recipe& r, const Grid& g, double k, double s) {
  auto f = [&](double u) { return std::min(1.0, u * k) * s; };
  const double xc = (r.ci + 0.5) * g.cx, yc = (r.cj + 0.5) * g.cy, h = g.height;
  const double hm = std::min(g.hx_max, g.hy_max);
  Obstacle o;
  o.kind = r.kind;
  switch (r.kind) {
    case ShapeKind::Box:
      if (r.pillar) {  // square pillar
        o.half = {f(r.ux) * hm, f(r.ux) * hm, h / 2};
      } else {
        o.half = {f(r.ux) * g.hx_max, f(r.uy) * g.hy_max, f(r.uz) * h / 2};
      }
      break;
    case ShapeKind::Cylinder:
      o.half = {f(r.ux) * hm, f(r.ux) * hm, r.pillar ? h / 2 : f(r.uz) * h / 2};
      break;
    case ShapeKind::Sphere: {
      const double rad = f(r.ux) * std::min(hm, h / 2);
      o.half = {rad, rad, rad};
      break;
    }
  }
  o.center[0] = xc + (2 * r.jx - 1) * (g.hx_max - o.half[0]);
  o.center[1] = yc + (2 * r.jy - 1) * (g.hy_max - o.half[1]);
  if (r.pillar || !r.floating) {
    o.center[2] = o.half[2];  // standing on the floor
  } else {
    o.center[2] = o.half[2] + r.jz * (h - 2 * o.half[2]);
  }
  return o;
}

Recipe draw_recipe(Scene scene, int ci, int cj, Rng& rng) {
  Recipe r;
  r.ci = ci;
  r.cj = cj;
  r.jx = rng.uniform();
  r.jy = rng.uniform();
  r.ux = rng.uniform(0.45, 1.0);
  r.uy = rng.uniform(0.45, 1.0);
  switch (scene) {
    case Scene::I: r.kind = ShapeKind::Box; break;
    case Scene::II: r.kind = ShapeKind::Cylinder; break;
    case Scene::III: {
      r.pillar = false;
      const auto kind = rng.below(4);  // box, cylinder, sphere, floating block
      r.uz = rng.uniform(0.3, 1.0);
      r.jz = rng.uniform(0.3, 1.0);
      if (kind == 0) r.kind = ShapeKind::Box;
      if (kind == 1) r.kind = ShapeKind::Cylinder;
      if (kind == 2) {
        r.kind = ShapeKind::Sphere;
        r.floating = true;
      }
      if (kind == 3) {
        r.kind = ShapeKind::Box;
        r.floating = true;
        r.uz = rng.uniform(0.2, 0.6);
      }
      break;
    }
  }
  return r;
}

double total_volume(const std::vector<Recipe>& rs, size_t n, const Grid& g, double k) {
  double v = 0;
  for (size_t i = 0; i < n; ++i) v += volume(realise(rs[i], g, k, 1.0));
  return v;
}

// Largest k any recipe needs before all its fractions saturate.
double saturating_k(const std::vector<Recipe>& rs) {
  double lo = 1.0;
  for (const auto& r : rs) lo = std::min({lo, r.ux, r.uy, r.uz});
  return 1.0 / lo;
}

template <typename F>
double bisect(F volume_at, double lo, double hi, double target) {
  for (int it = 0; it < 200 && hi - lo > 1e-15 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    (volume_at(mid) < target ? lo : hi) = mid;
  }
  return hi;
}

std::vector<Obstacle> place_obstacles(const MapDef& d, const Grid& g, Rng& rng) {
  const double arena_volume = d.arena.size_x * d.arena.size_y * d.arena.size_z;
  const double target = d.density_pct / 100.0 * arena_volume;
  std::vector<Obstacle> out;
  if (target <= 0) return out;

  std::vector<Recipe> rs;
  for (int i = 0; i < g.nx; ++i)
    for (int j = 0; j < g.ny; ++j) rs.push_back(draw_recipe(d.scene, i, j, rng));
  for (size_t i = rs.size(); i > 1; --i) std::swap(rs[i - 1], rs[rng.below(i)]);  // Fisher-Yates

  // 1) Greedy: whole obstacles in random cell order, the last one shrunk to fit.
  double acc = 0;
  for (size_t i = 0; i < rs.size(); ++i) {
    const double v = volume(realise(rs[i], g, 1.0, 1.0));
    if (acc + v >= target) {
      const double s =
          bisect([&](double x) { return acc + volume(realise(rs[i], g, 1.0, x)); }, 0.0, 1.0, target);
      for (size_t j = 0; j < i; ++j) out.push_back(realise(rs[j], g, 1.0, 1.0));
      out.push_back(realise(rs[i], g, 1.0, s));
      return out;
    }
    acc += v;
  }
  // 2) Every cell holds one: grow them all. 3) Scene III: turn cells into
  // full-size floor-to-ceiling boxes until the density is reachable.
  size_t converted = 0;
  while (total_volume(rs, rs.size(), g, saturating_k(rs)) < target) {
    if (d.scene != Scene::III || converted == rs.size()) {
      const double max_pct = 100.0 * total_volume(rs, rs.size(), g, saturating_k(rs)) / arena_volume;
      throw std::invalid_argument("sim.map.density " + std::to_string(d.density_pct) +
                                  "% is above what scene " + scene_name(d.scene) + " reaches with corridor " +
                                  std::to_string(d.corridor) + " m and cell " + std::to_string(d.cell_size) +
                                  " m (" + std::to_string(max_pct) + "%)");
    }
    Recipe& r = rs[converted++];
    r.kind = ShapeKind::Box;
    r.pillar = true;
    r.floating = false;
    r.ux = r.uy = r.uz = 1.0;
  }
  const double k =
      bisect([&](double x) { return total_volume(rs, rs.size(), g, x); }, 1.0, saturating_k(rs), target);
  for (const auto& r : rs) out.push_back(realise(r, g, k, 1.0));
  return out;
}

// Starts and goals on the corridor crossings (grid nodes), each goal the point
// reflection of its start through the arena centre: every straight path
// crosses every other one near the centre.
void place_drones(const MapDef& d, const Grid& g, Rng& rng, Map& m) {
  struct Pair {
    int i, j;
  };
  std::vector<Pair> pairs;
  for (int i = 1; i < g.nx; ++i)
    for (int j = 1; j < g.ny; ++j) {
      const int ri = g.nx - i, rj = g.ny - j;
      if (i * g.ny + j < ri * g.ny + rj) pairs.push_back({i, j});  // each pair once, no fixed point
    }
  const double h = d.arena.size_z;
  const double z_lo = std::max(0.5, d.drone_radius + d.path_margin + 0.1);
  std::vector<double> levels;
  for (double z = z_lo; z <= h - z_lo + 1e-9; z += d.start_z_spacing)
    levels.push_back(std::round(z * 1e6) / 1e6);
  if (pairs.empty() || levels.empty())
    throw std::invalid_argument(
        "sim.arena is too small for drones: it needs at least 2 x 2 cells and height > " +
        std::to_string(2 * z_lo) + " m");
  const size_t slots = pairs.size() * levels.size();
  if (static_cast<size_t>(d.drones) > slots)
    throw std::invalid_argument("sim.drones " + std::to_string(d.drones) +
                                " is more than this arena holds (" + std::to_string(slots) +
                                " start/goal slots)");
  for (const auto& p : pairs)
    for (double z : levels)
      for (int flip = 0; flip < 2; ++flip) {
        const int i = flip ? g.nx - p.i : p.i, j = flip ? g.ny - p.j : p.j;
        m.slot_starts.emplace_back(i * g.cx, j * g.cy, z);
        m.slot_goals.emplace_back(d.arena.size_x - i * g.cx, d.arena.size_y - j * g.cy, h - z);
      }
  for (size_t i = pairs.size(); i > 1; --i) std::swap(pairs[i - 1], pairs[rng.below(i)]);
  std::vector<std::vector<bool>> used(pairs.size(), std::vector<bool>(levels.size(), false));
  for (int k = 0; k < d.drones; ++k) {
    const size_t p = static_cast<size_t>(k) % pairs.size();  // spread over pairs first
    size_t l = rng.below(levels.size());
    while (used[p][l]) l = (l + 1) % levels.size();
    used[p][l] = true;
    const bool flip = rng.below(2) == 1;
    const int i = flip ? g.nx - pairs[p].i : pairs[p].i, j = flip ? g.ny - pairs[p].j : pairs[p].j;
    const Eigen::Vector3d start(i * g.cx, j * g.cy, levels[l]);
    m.starts.push_back(start);
    m.goals.emplace_back(d.arena.size_x - start[0], d.arena.size_y - start[1], h - start[2]);
  }
}

}  // namespace

const char* scene_name(Scene s) {
  switch (s) {
    case Scene::I: return "I";
    case Scene::II: return "II";
    case Scene::III: return "III";
  }
  return "?";
}

void validate(const MapDef& d) {
  auto positive = [](double v, const std::string& name) {
    if (!(v > 0) || !std::isfinite(v)) throw std::invalid_argument(name + " must be > 0");
  };
  if (!(d.density_pct >= 0 && d.density_pct <= 60))
    throw std::invalid_argument("sim.map.density must be in [0, 60] percent, got " +
                                std::to_string(d.density_pct));
  positive(d.arena.size_x, "sim.arena.size[0]");
  positive(d.arena.size_y, "sim.arena.size[1]");
  positive(d.arena.size_z, "sim.arena.size[2]");
  if (d.arena.size_z > 30)
    throw std::invalid_argument("sim.arena.size[2] must be <= 30 m (the altitude band)");
  if (d.drones < 1) throw std::invalid_argument("sim.drones must be >= 1, got " + std::to_string(d.drones));
  positive(d.drone_radius, "drone radius");
  positive(d.cell_size, "sim.map.cell_size");
  if (!(d.path_margin >= 0)) throw std::invalid_argument("sim.map.path_margin must be >= 0");
  if (d.corridor < 2 * (d.drone_radius + d.path_margin))
    throw std::invalid_argument("sim.map.corridor must be >= 2 (drone radius + sim.map.path_margin)");
  if (d.corridor >= d.cell_size) throw std::invalid_argument("sim.map.corridor must be < sim.map.cell_size");
  if (d.start_z_spacing < 2 * d.drone_radius + d.path_margin)
    throw std::invalid_argument("sim.map.start_z_spacing must be >= 2 drone radius + sim.map.path_margin");
}

Map generate_map(const MapDef& def) {
  validate(def);
  Grid g;
  g.nx = std::max(1, static_cast<int>(std::lround(def.arena.size_x / def.cell_size)));
  g.ny = std::max(1, static_cast<int>(std::lround(def.arena.size_y / def.cell_size)));
  g.cx = def.arena.size_x / g.nx;
  g.cy = def.arena.size_y / g.ny;
  g.height = def.arena.size_z;
  g.hx_max = g.cx / 2 - def.corridor / 2;
  g.hy_max = g.cy / 2 - def.corridor / 2;
  if (g.hx_max <= 0 || g.hy_max <= 0)
    throw std::invalid_argument("sim.map.corridor must be < sim.map.cell_size");

  Map m;
  m.def = def;
  Rng rng(def.seed * 0x2545F4914F6CDD1Dull + static_cast<std::uint64_t>(def.scene));
  m.obstacles = place_obstacles(def, g, rng);
  double v = 0;
  for (const auto& o : m.obstacles) v += volume(o);
  m.density = v / (def.arena.size_x * def.arena.size_y * def.arena.size_z);
  place_drones(def, g, rng, m);

  const PathCheckResult pc = check_paths(m);
  if (!pc.all_connected)
    throw std::runtime_error("map generator bug: a start has no collision-free path to its goal");
  return m;
}

}  // namespace dtppo::sim
