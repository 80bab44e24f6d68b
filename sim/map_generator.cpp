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
  int shape = 0;          // scene III draw: 0 box, 1 cylinder, 2 sphere, 3 floating block
  double ux = 1, uy = 1, uz = 1;
  double jx = .5, jy = .5, jz = .5;
  double ux01 = 1, uy01 = 1, uz01 = 1;  // the raw uniform draws behind ux, uy, uz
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

// The random draws of one cell; the same stream whatever the distribution, so
// changing ObstacleGenDef changes sizes, never which cell gets which shape.
Recipe draw_recipe(Scene scene, int ci, int cj, Rng& rng) {
  Recipe r;
  r.ci = ci;
  r.cj = cj;
  r.jx = rng.uniform();
  r.jy = rng.uniform();
  r.ux01 = rng.uniform();
  r.uy01 = rng.uniform();
  switch (scene) {
    case Scene::I: r.kind = ShapeKind::Box; break;
    case Scene::II: r.kind = ShapeKind::Cylinder; break;
    case Scene::III: {
      r.pillar = false;
      r.shape = static_cast<int>(rng.below(4));  // box, cylinder, sphere, floating block
      r.uz01 = rng.uniform();
      r.jz = rng.uniform(0.3, 1.0);
      if (r.shape == 0) r.kind = ShapeKind::Box;
      if (r.shape == 1) r.kind = ShapeKind::Cylinder;
      if (r.shape == 2) {
        r.kind = ShapeKind::Sphere;
        r.floating = true;
      }
      if (r.shape == 3) {
        r.kind = ShapeKind::Box;
        r.floating = true;
        r.uz01 = rng.uniform();
      }
      break;
    }
  }
  return r;
}

// Sizes from the raw draws. The default ObstacleGenDef gives exactly the
// numbers of rng.uniform(0.45, 1.0) and rng.uniform(0.3, 1.0).
void apply_distribution(Recipe& r, const ObstacleGenDef& g) {
  r.ux = g.size_lo + (g.size_hi - g.size_lo) * r.ux01;
  r.uy = g.size_lo + (g.size_hi - g.size_lo) * r.uy01;
  if (!r.pillar) {
    r.uz = r.shape == 3 ? 0.2 + (0.6 - 0.2) * r.uz01 : g.height_lo + (g.height_hi - g.height_lo) * r.uz01;
  }
}

void make_pillar(Recipe& r) {  // a scene III cell turned into a floor-to-ceiling box of its own size
  r.kind = ShapeKind::Box;
  r.pillar = true;
  r.floating = false;
  r.uy = r.ux;
  r.uz = 1.0;
}

double total_volume(const std::vector<Recipe>& rs, size_t n, const Grid& g, double k) {
  double v = 0;
  for (size_t i = 0; i < n; ++i) v += volume(realise(rs[i], g, k, 1.0));
  return v;
}

// Largest k any of the first n recipes needs before all its fractions saturate.
double saturating_k(const std::vector<Recipe>& rs, size_t n) {
  double lo = 1.0;
  for (size_t i = 0; i < n; ++i) lo = std::min({lo, rs[i].ux, rs[i].uy, rs[i].uz});
  return 1.0 / lo;
}
double saturating_k(const std::vector<Recipe>& rs) {
  return saturating_k(rs, rs.size());
}

template <typename F>
double bisect(F volume_at, double lo, double hi, double target) {
  for (int it = 0; it < 200 && hi - lo > 1e-15 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    (volume_at(mid) < target ? lo : hi) = mid;
  }
  return hi;
}

// Every cell's recipe, in the random cell order (the same draws for every
// ObstacleGenDef), sized by the default distribution.
std::vector<Recipe> draw_recipes(const MapDef& d, const Grid& g, Rng& rng) {
  std::vector<Recipe> rs;
  for (int i = 0; i < g.nx; ++i)
    for (int j = 0; j < g.ny; ++j) rs.push_back(draw_recipe(d.scene, i, j, rng));
  for (size_t i = rs.size(); i > 1; --i) std::swap(rs[i - 1], rs[rng.below(i)]);  // Fisher-Yates
  const ObstacleGenDef defaults;
  for (auto& r : rs) apply_distribution(r, defaults);
  return rs;
}

// Automatic mode (gen.count == 0).
std::vector<Obstacle> place_auto(const MapDef& d, const Grid& g, std::vector<Recipe> rs) {
  const double arena_volume = d.arena.size_x * d.arena.size_y * d.arena.size_z;
  const double target = d.density_pct / 100.0 * arena_volume;
  std::vector<Obstacle> out;
  if (target <= 0) return out;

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

// Tuned mode (gen.count > 0): the first `count` cells of the random order,
// sized by gen; `pillars` of them floor-to-ceiling boxes in scene III.
std::vector<Recipe> tuned_recipes(const MapDef& d, std::vector<Recipe> rs) {
  const ObstacleGenDef& gen = d.gen;
  if (static_cast<size_t>(gen.count) > rs.size())
    throw std::invalid_argument("sim.map.gen.count " + std::to_string(gen.count) + " is more than the " +
                                std::to_string(rs.size()) + " cells of this arena");
  for (size_t i = 0; i < rs.size(); ++i) {
    apply_distribution(rs[i], gen);
    if (d.scene == Scene::III && i < static_cast<size_t>(gen.pillars)) make_pillar(rs[i]);
  }
  return rs;
}

std::vector<Obstacle> place_tuned(const MapDef& d, const Grid& g, const std::vector<Recipe>& drawn,
                                  double* growth, bool* fallback) {
  const double arena_volume = d.arena.size_x * d.arena.size_y * d.arena.size_z;
  const double target = d.density_pct / 100.0 * arena_volume;
  const std::vector<Recipe> rs = tuned_recipes(d, drawn);
  std::vector<Obstacle> out;
  size_t n = static_cast<size_t>(d.gen.count);
  *growth = 1;
  *fallback = false;
  if (target <= 0) return out;
  if (std::fabs(total_volume(rs, n, g, 1.0) - target) <= d.density_tolerance_pp / 100.0 * arena_volume) {
    for (size_t i = 0; i < n; ++i) out.push_back(realise(rs[i], g, 1.0, 1.0));
    return out;
  }
  // Exact fix-up: one growth factor on every size fraction (capped at 1, the
  // corridor), adding the next cell of the order if even that is not enough.
  for (; n <= rs.size(); ++n) {
    if (total_volume(rs, n, g, saturating_k(rs, n)) < target) continue;
    *growth = bisect([&](double x) { return total_volume(rs, n, g, x); }, 0.0, saturating_k(rs, n), target);
    for (size_t i = 0; i < n; ++i) out.push_back(realise(rs[i], g, *growth, 1.0));
    return out;
  }
  *fallback = true;
  *growth = 1;
  return place_auto(d, g, drawn);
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
  const ObstacleGenDef& gen = d.gen;
  if (gen.count < 0) throw std::invalid_argument("sim.map.gen.count must be >= 0 (0: automatic)");
  if (gen.pillars < 0 || gen.pillars > gen.count)
    throw std::invalid_argument("sim.map.gen.pillars must be in [0, sim.map.gen.count]");
  if (!(gen.size_lo > 0 && gen.size_lo <= gen.size_hi && gen.size_hi <= 1))
    throw std::invalid_argument("sim.map.gen.size must satisfy 0 < size_lo <= size_hi <= 1");
  if (!(gen.height_lo > 0 && gen.height_lo <= gen.height_hi && gen.height_hi <= 1))
    throw std::invalid_argument("sim.map.gen.height must satisfy 0 < height_lo <= height_hi <= 1");
  if (!(d.density_tolerance_pp > 0 && d.density_tolerance_pp < 100))
    throw std::invalid_argument("sim.map.density_tolerance must be in (0, 100) percentage points");
  if (d.start_z_spacing < 2 * d.drone_radius + d.path_margin)
    throw std::invalid_argument("sim.map.start_z_spacing must be >= 2 drone radius + sim.map.path_margin");
}

namespace {

Grid make_grid(const MapDef& def) {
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
  return g;
}

}  // namespace

ObstacleDraft draft_obstacles(const MapDef& def) {
  validate(def);
  if (def.gen.count <= 0) throw std::invalid_argument("draft_obstacles needs sim.map.gen.count > 0");
  const Grid g = make_grid(def);
  Rng rng(def.seed * 0x2545F4914F6CDD1Dull + static_cast<std::uint64_t>(def.scene));
  const std::vector<Recipe> rs = tuned_recipes(def, draw_recipes(def, g, rng));
  ObstacleDraft out;
  double v = 0;
  for (size_t i = 0; i < static_cast<size_t>(def.gen.count); ++i) {
    out.obstacles.push_back(realise(rs[i], g, 1.0, 1.0));
    v += volume(out.obstacles.back());
  }
  out.density = v / (def.arena.size_x * def.arena.size_y * def.arena.size_z);
  return out;
}

Map generate_map(const MapDef& def) {
  validate(def);
  const Grid g = make_grid(def);
  Map m;
  m.def = def;
  Rng rng(def.seed * 0x2545F4914F6CDD1Dull + static_cast<std::uint64_t>(def.scene));
  const std::vector<Recipe> drawn = draw_recipes(def, g, rng);
  m.obstacles =
      def.gen.count > 0 ? place_tuned(def, g, drawn, &m.growth, &m.fallback) : place_auto(def, g, drawn);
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
