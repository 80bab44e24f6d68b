#include "tune/map_tune.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <nlopt.hpp>
#include <sstream>
#include <stdexcept>

#include "sim/map_generator.h"
#include "sim/map_presets.h"

namespace dtppo::tune {
namespace {

constexpr std::uint64_t kEvalSeedStride = 7919;  // eval/evaluate.h: episode k flies seed + 7919 k
constexpr double kSizeScale = 0.1;               // a 0.1 shift of a range end costs 1
constexpr double kDensityScale = 0.25;           // pp: 0.25 pp of expected-density error costs 1
constexpr double kPillarScale = 0.1;             // a 10 % pillar share costs 1
constexpr double kOwnScale = 0.05;               // pp: the preset's own layout, 0.05 pp off costs 1

const sim::ObstacleGenDef kNominal{};

struct Problem {
  const MapTuneDef* def = nullptr;
  sim::MapDef map;  // the preset with gen.count / gen.pillars set
  bool heights = false;
  double pillar_cost = 0;
  // Cache of the last point (NLopt calls objective and constraints with the same x).
  std::vector<double> last_x;
  double d_seed = 0, e_mean = 0, corridor = 0;
  long evals = 0;
  // Best feasible point seen.
  std::vector<double> best_x;
  double best_f = std::numeric_limits<double>::infinity();
};

sim::ObstacleGenDef gen_at(const Problem& p, const double* x) {
  sim::ObstacleGenDef g = p.map.gen;
  g.size_lo = x[0];
  g.size_hi = x[1];
  if (p.heights) {
    g.height_lo = x[2];
    g.height_hi = x[3];
  }
  return g;
}

// The generator rejects lo > hi; COBYLA may step there while the spread
// constraint is violated. Evaluate at the ordered range (the constraint still
// sees the raw x).
sim::MapDef map_at(const Problem& p, const double* x, std::uint64_t seed) {
  sim::MapDef m = p.map;
  m.gen = gen_at(p, x);
  if (m.gen.size_lo > m.gen.size_hi) std::swap(m.gen.size_lo, m.gen.size_hi);
  if (m.gen.height_lo > m.gen.height_hi) std::swap(m.gen.height_lo, m.gen.height_hi);
  m.seed = seed;
  return m;
}

void evaluate(Problem& p, const double* x, unsigned n) {
  if (p.last_x.size() == n && std::equal(x, x + n, p.last_x.begin())) return;
  p.last_x.assign(x, x + n);
  ++p.evals;
  const sim::ObstacleDraft own = sim::draft_obstacles(map_at(p, x, p.map.seed));
  p.d_seed = 100 * own.density;
  p.corridor = min_corridor(p.map, own.obstacles);
  double sum = 0;
  const int K = p.def->expectation_seeds;
  for (int k = 1; k <= K; ++k)
    sum +=
        100 * sim::draft_obstacles(map_at(p, x, p.map.seed + kEvalSeedStride * static_cast<std::uint64_t>(k)))
                  .density;
  p.e_mean = K > 0 ? sum / K : p.d_seed;
}

double objective_value(const Problem& p, const double* x, unsigned n) {
  double f = std::pow((p.e_mean - p.map.density_pct) / kDensityScale, 2) +
             std::pow((p.d_seed - p.map.density_pct) / kOwnScale, 2) + p.pillar_cost;
  const double nom[4] = {kNominal.size_lo, kNominal.size_hi, kNominal.height_lo, kNominal.height_hi};
  for (unsigned i = 0; i < n; ++i) f += std::pow((x[i] - nom[i]) / kSizeScale, 2);
  return f;
}

// Constraint values (<= 0 is feasible) at the cached point.
std::vector<double> constraints(const Problem& p, const double* x) {
  const double tol = p.def->tolerance_pp - p.def->margin_pp;
  std::vector<double> c = {p.d_seed - p.map.density_pct - tol, p.map.density_pct - p.d_seed - tol,
                           x[0] + p.def->min_spread - x[1], p.map.corridor - p.corridor};
  if (p.heights) c.push_back(x[2] + p.def->min_spread - x[3]);
  return c;
}

double nlopt_objective(unsigned n, const double* x, double* grad, void* data) {
  (void)grad;  // derivative-free
  auto& p = *static_cast<Problem*>(data);
  evaluate(p, x, n);
  const double f = objective_value(p, x, n);
  bool feasible = true;
  for (double c : constraints(p, x)) feasible = feasible && c <= 1e-12;
  if (feasible && f < p.best_f) {
    p.best_f = f;
    p.best_x.assign(x, x + n);
  }
  return f;
}

struct ConstraintRef {
  Problem* p;
  int index;
};

double nlopt_constraint(unsigned n, const double* x, double* grad, void* data) {
  (void)grad;
  auto* ref = static_cast<ConstraintRef*>(data);
  evaluate(*ref->p, x, n);
  return constraints(*ref->p, x)[static_cast<std::size_t>(ref->index)];
}

double drawn_pct(const sim::MapDef& m) {
  return 100 * sim::draft_obstacles(m).density;
}

}  // namespace

void validate(const MapTuneDef& d) {
  if (!(d.tolerance_pp > 0)) throw std::invalid_argument("tune map: tolerance must be > 0 pp");
  if (!(d.margin_pp >= 0 && d.margin_pp < d.tolerance_pp))
    throw std::invalid_argument("tune map: margin must be in [0, tolerance)");
  if (d.expectation_seeds < 0) throw std::invalid_argument("tune map: expectation seeds must be >= 0");
  if (!(d.min_size > 0 && d.min_size + d.min_spread <= 1))
    throw std::invalid_argument("tune map: need 0 < min size and min size + min spread <= 1");
  if (!(d.min_spread >= 0)) throw std::invalid_argument("tune map: min spread must be >= 0");
  if (d.max_evals <= 0) throw std::invalid_argument("tune map: the evaluation budget must be positive");
  sim::validate(d.base);
}

double min_corridor(const sim::MapDef& def, const std::vector<sim::Obstacle>& obstacles) {
  const int nx = std::max(1, static_cast<int>(std::lround(def.arena.size_x / def.cell_size)));
  const int ny = std::max(1, static_cast<int>(std::lround(def.arena.size_y / def.cell_size)));
  const double cx = def.arena.size_x / nx, cy = def.arena.size_y / ny;
  double gap = std::min(cx, cy) / 2;  // no obstacle: the whole cell
  for (const auto& o : obstacles) {
    const double i = std::floor(o.center[0] / cx), j = std::floor(o.center[1] / cy);
    gap = std::min({gap, o.center[0] - o.half[0] - i * cx, (i + 1) * cx - (o.center[0] + o.half[0]),
                    o.center[1] - o.half[1] - j * cy, (j + 1) * cy - (o.center[1] + o.half[1])});
  }
  return 2 * gap;
}

MapTuneResult tune_map_preset(const MapTuneDef& def, const std::string& name) {
  validate(def);
  sim::MapDef base = def.base;
  base.gen = sim::ObstacleGenDef{};  // untuned: the preset fixes scene, density and seed only
  sim::MapDef map = sim::preset_map(name, base);
  map.density_tolerance_pp = def.tolerance_pp;
  const int cells = std::max(1, static_cast<int>(std::lround(map.arena.size_x / map.cell_size))) *
                    std::max(1, static_cast<int>(std::lround(map.arena.size_y / map.cell_size)));
  const bool heights = map.scene == sim::Scene::III;
  const unsigned dim = heights ? 4 : 2;
  const double target = map.density_pct;
  const double tol = def.tolerance_pp - def.margin_pp;

  MapTuneResult r;
  r.name = name;
  r.target_pct = target;
  double best_f = std::numeric_limits<double>::infinity();
  std::vector<double> best_x;
  sim::ObstacleGenDef best_gen;
  if (target <= 0) throw std::invalid_argument("tune map: " + name + " has density 0, nothing to tune");

  const double lo_x[4] = {def.min_size, def.min_size + def.min_spread, def.min_size,
                          def.min_size + def.min_spread};
  const double hi_x[4] = {1.0 - def.min_spread, 1.0, 1.0 - def.min_spread, 1.0};
  for (int count = 1; count <= cells; ++count)
    for (int pillars = 0; pillars <= (heights ? count : 0); ++pillars) {
      Problem p;
      p.def = &def;
      p.map = map;
      p.map.gen.count = count;
      p.map.gen.pillars = pillars;
      p.heights = heights;
      p.pillar_cost = std::pow(static_cast<double>(pillars) / count / kPillarScale, 2);
      if (p.pillar_cost >= best_f) continue;  // cannot win
      // The drawn density grows with every range end: prune counts whose
      // extremes cannot reach the target band at this seed.
      const sim::ObstacleGenDef corner_hi = gen_at(p, std::vector<double>{1, 1, 1, 1}.data());
      const sim::ObstacleGenDef corner_lo = gen_at(p, lo_x);
      sim::MapDef m = p.map;
      m.gen = corner_hi;
      if (drawn_pct(m) < target - tol) continue;
      m.gen = corner_lo;
      if (drawn_pct(m) > target + tol) continue;

      ++r.candidates;
      nlopt::opt opt(nlopt::LN_COBYLA, dim);
      opt.set_lower_bounds(std::vector<double>(lo_x, lo_x + dim));
      opt.set_upper_bounds(std::vector<double>(std::begin(hi_x), std::begin(hi_x) + dim));
      opt.set_min_objective(nlopt_objective, &p);
      const int n_constraints = heights ? 5 : 4;
      std::vector<ConstraintRef> refs;
      refs.reserve(static_cast<std::size_t>(n_constraints));
      for (int c = 0; c < n_constraints; ++c) {
        refs.push_back({&p, c});
        opt.add_inequality_constraint(nlopt_constraint, &refs.back(), 1e-9);
      }
      opt.set_xtol_abs(1e-7);
      opt.set_maxeval(def.max_evals);
      opt.set_initial_step(0.05);
      std::vector<double> x = {kNominal.size_lo, kNominal.size_hi, kNominal.height_lo, kNominal.height_hi};
      x.resize(dim);
      double f = 0;
      try {
        opt.optimize(x, f);
      } catch (const std::runtime_error&) {
        // roundoff-limited and friends: keep the best feasible point recorded below
      }
      r.evaluations += p.evals;
      if (!p.best_x.empty() && p.best_f < best_f) {
        best_f = p.best_f;
        best_x = p.best_x;
        best_gen = gen_at(p, best_x.data());
      }
    }
  if (best_x.empty()) return r;

  // Verify with the generator itself.
  r.gen = best_gen;
  r.objective = best_f;
  sim::MapDef m = map;
  m.gen = best_gen;
  const sim::Map full = sim::generate_map(m);  // throws if the path check fails
  r.density_pct = 100 * full.density;
  r.paths_ok = true;
  r.min_corridor = min_corridor(m, full.obstacles);
  double sum = 0, sum2 = 0;
  const int K = def.expectation_seeds;
  for (int k = 1; k <= K; ++k) {
    sim::MapDef e = m;
    e.seed = m.seed + kEvalSeedStride * static_cast<std::uint64_t>(k);
    const double d = drawn_pct(e);
    sum += d;
    sum2 += d * d;
    const sim::Map em = sim::generate_map(e);  // the eval layout itself, path-checked
    if (em.growth != 1 || em.fallback) ++r.eval_layouts_fixed_up;
    if (em.fallback)
      ++r.eval_layouts_fallback;
    else
      r.eval_growth_max_dev = std::max(r.eval_growth_max_dev, std::fabs(em.growth - 1));
  }
  r.expected_pct = K > 0 ? sum / K : r.density_pct;
  r.expected_sd_pct = K > 1 ? std::sqrt(std::max(0.0, (sum2 - sum * sum / K) / (K - 1))) : 0;
  r.ok = full.growth == 1 && !full.fallback && std::fabs(r.density_pct - target) <= def.tolerance_pp &&
         r.min_corridor >= m.corridor - 1e-9;
  return r;
}

std::string tuned_maps_yaml(const MapTuneDef& def, const std::vector<MapTuneResult>& results) {
  std::ostringstream o;
  o << std::setprecision(17);
  o << "# dtppo tune map: obstacle count and size distribution per preset (sim::ObstacleGenDef)\n";
  o << "geometry: {arena: [" << def.base.arena.size_x << ", " << def.base.arena.size_y << ", "
    << def.base.arena.size_z << "], cell_size: " << def.base.cell_size << ", corridor: " << def.base.corridor
    << "}\n";
  o << "tolerance_pp: " << def.tolerance_pp << "\nexpectation_seeds: " << def.expectation_seeds
    << "\npresets:\n";
  for (const auto& r : results) {
    o << "  " << r.name << ":\n";
    o << "    ok: " << (r.ok ? "true" : "false") << "\n";
    o << "    count: " << r.gen.count << "\n    pillars: " << r.gen.pillars << "\n";
    o << "    size: [" << r.gen.size_lo << ", " << r.gen.size_hi << "]\n";
    o << "    height: [" << r.gen.height_lo << ", " << r.gen.height_hi << "]\n";
    o << std::setprecision(6);
    o << "    target_pct: " << r.target_pct << "\n    density_pct: " << r.density_pct << "\n";
    o << "    expected_pct: " << r.expected_pct << "\n    expected_sd_pct: " << r.expected_sd_pct << "\n";
    o << "    eval_layouts_fixed_up: " << r.eval_layouts_fixed_up
      << "\n    eval_layouts_fallback: " << r.eval_layouts_fallback
      << "\n    eval_growth_max_dev: " << r.eval_growth_max_dev << "\n";
    o << "    min_corridor_m: " << r.min_corridor << "\n    paths_ok: " << (r.paths_ok ? "true" : "false")
      << "\n";
    o << "    objective: " << r.objective << "\n    candidates: " << r.candidates
      << "\n    evaluations: " << r.evaluations << "\n";
    o << std::setprecision(17);
  }
  return o.str();
}

std::string tuned_maps_cpp(const std::vector<MapTuneResult>& results) {
  std::ostringstream o;
  o << std::setprecision(17);
  for (const auto& r : results) {
    if (!r.ok) continue;
    o << "      {\"" << r.name << "\", {" << r.gen.count << ", " << r.gen.pillars << ", " << r.gen.size_lo
      << ", " << r.gen.size_hi << ", " << r.gen.height_lo << ", " << r.gen.height_hi << "}},\n";
  }
  return o.str();
}

}  // namespace dtppo::tune
