// `dtppo tune`: Ceres / NLopt tuning (docs/TUNE.md). `tune sysid` fits the
// drone model to a flight log, `tune map` solves for the map generator's
// obstacle count and size distribution per preset, `tune reward` searches the
// reward weights with short training runs scored on held-out maps.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

#include "command.h"
#include "eval/evaluate.h"
#include "file_guard.h"
#include "policy/blob_export.h"
#include "policy/runtime_policy.h"
#include "ppo/ppo_trainer.h"
#include "sim/map_generator.h"
#include "sim/map_presets.h"
#include "sim/observation_layout.h"
#include "sim_config.h"
#include "train_config.h"
#include "tune/map_tune.h"
#include "tune/reward_search.h"
#include "tune/sysid.h"

namespace dtppo::cli {
namespace {

struct SysidOptions {
  std::string log;
  std::string out;
  int ctrl_hz = 240;
  int physics_hz = 240;
  double mass = 0;  // 0: the CF2X nominal mass
  std::vector<std::string> fit{"kf", "km", "ixx", "iyy", "izz"};
  int iterations = 100;
};

int run_sysid(const SysidOptions& o) {
  refuse_overwriting_input("tune sysid --out", o.out, {o.log});
  if (!(std::isfinite(o.mass) && o.mass >= 0 && o.mass < 100))
    throw UsageError("tune sysid: --mass must be in [0, 100) kg (0: the CF2X nominal mass), got " +
                     std::to_string(o.mass));
  if (o.ctrl_hz <= 0 || o.physics_hz <= 0)
    throw UsageError("tune sysid: --ctrl-hz and --physics-hz must be positive");
  if (o.iterations <= 0)
    throw UsageError("tune sysid: --iterations must be positive, got " + std::to_string(o.iterations));
  std::ifstream in(o.log);
  if (!in) throw UsageError("tune sysid: cannot open log '" + o.log + "'");
  std::vector<sim::TraceRow> log;
  try {
    log = tune::read_flight_log(in, o.log);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  tune::SysidDef def = tune::DefaultSysidDef();
  def.rates.ctrl_hz = o.ctrl_hz;
  def.rates.physics_hz = o.physics_hz;
  if (o.mass > 0) def.initial.mass = o.mass;
  def.free = o.fit;
  def.max_iterations = o.iterations;
  tune::SysidResult r;
  try {
    r = tune::fit_drone_model(def, log);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  std::cout << "sysid: " << r.rows_used << " control steps, " << r.iterations << " iterations, "
            << (r.converged ? "converged" : "NOT converged") << "\n";
  std::cout << "sysid: " << r.summary << "\n";
  std::cout << std::setprecision(6) << "one-step residual RMS: velocity " << r.rms_vel_before << " -> "
            << r.rms_vel_after << " m/s, body rate " << r.rms_rate_before << " -> " << r.rms_rate_after
            << " rad/s\n";
  std::cout << "parameter        initial          fitted     1-sigma   change\n";
  for (const auto& p : r.parameters)
    std::cout << std::left << std::setw(8) << p.name << std::right << std::setw(15) << p.initial
              << std::setw(16) << p.value << std::setw(12) << p.stddev << std::setw(8) << std::fixed
              << std::setprecision(2) << 100.0 * (p.value / p.initial - 1.0) << "%" << std::defaultfloat
              << std::setprecision(6) << "\n";
  std::cout << "mass " << r.fitted.mass << " kg is pinned (states and RPMs only determine kf/mass)\n";
  if (!o.out.empty()) {
    std::ofstream f(o.out);
    if (!f) throw std::runtime_error("cannot write " + o.out);
    f << tune::drone_model_yaml(r);
    std::cout << "wrote " << o.out << "\n";
  }
  return r.converged ? kExitOk : kExitFailure;
}

// ---------------------------------------------------------------- tune map

struct MapOptions {
  ConfigOptions cfg;
  std::string maps = "all";
  std::string out;           // YAML
  bool cpp = false;          // print the C++ table rows
  std::string update_table;  // rewrite the rows between the TUNED-TABLE markers of this file
  int evals = 300;
  double tolerance = 0.25;
  int seeds = 16;
};

std::vector<std::string> preset_list(const std::string& spec) {
  std::vector<std::string> out;
  if (spec == "all" || spec == "train")
    for (const auto& n : sim::training_map_names()) out.push_back(n);
  if (spec == "all" || spec == "test")
    for (const auto& n : sim::test_map_names()) out.push_back(n);
  if (out.empty()) out = split_list(spec);
  if (out.empty()) throw UsageError("tune map: --maps is empty");
  return out;
}

bool same_gen(const sim::ObstacleGenDef& a, const sim::ObstacleGenDef& b) {
  return a.count == b.count && a.pillars == b.pillars && a.size_lo == b.size_lo && a.size_hi == b.size_hi &&
         a.height_lo == b.height_lo && a.height_hi == b.height_hi;
}

void update_table_file(const std::string& path, const std::string& rows) {
  std::ifstream in(path);
  if (!in) throw UsageError("tune map: cannot read " + path);
  std::stringstream buf;
  buf << in.rdbuf();
  std::string text = buf.str();
  const std::string begin = "// TUNED-TABLE-BEGIN\n", end = "// TUNED-TABLE-END";
  const auto b = text.find(begin), e = text.find(end);
  if (b == std::string::npos || e == std::string::npos || e < b)
    throw UsageError("tune map: " + path + " has no TUNED-TABLE-BEGIN/END markers");
  const auto line_start = text.rfind('\n', e) + 1;  // keep the indentation of the END marker
  text = text.substr(0, b + begin.size()) + rows + text.substr(line_start);
  std::ofstream(path, std::ios::trunc) << text;
}

int run_tune_map(const MapOptions& o) {
  refuse_overwriting_input("tune map --out", o.out, o.cfg.files);
  bool printed = false;
  const config::Config cfg = load_config(o.cfg, &printed);
  if (printed) return kExitOk;
  tune::MapTuneDef def = tune::DefaultMapTuneDef();
  def.base = map_base_from_config(cfg);
  def.max_evals = o.evals;
  def.tolerance_pp = o.tolerance;
  def.margin_pp = std::min(def.margin_pp, o.tolerance / 5);
  def.expectation_seeds = o.seeds;
  tune::validate(def);
  const auto names = preset_list(o.maps);
  const bool table_geometry = sim::has_tuned_geometry(def.base);
  std::vector<tune::MapTuneResult> results;
  std::cout
      << "preset        count pill  size lo..hi    height lo..hi   drawn %   target  eval layouts % (sd)  "
         "fixed  corridor  paths  evals  table\n";
  bool all_ok = true;
  for (const auto& name : names) {
    const auto r = tune::tune_map_preset(def, name);
    results.push_back(r);
    all_ok = all_ok && r.ok;
    const sim::ObstacleGenDef* t = sim::tuned_obstacle_gen(name);
    const char* table = !table_geometry       ? "-"
                        : t == nullptr        ? "none"
                        : same_gen(*t, r.gen) ? "same"
                                              : "differs";
    std::ostringstream line;
    line << std::fixed << std::left << std::setw(13) << name << std::right << std::setw(6) << r.gen.count
         << std::setw(5) << r.gen.pillars << std::setprecision(3) << std::setw(8) << r.gen.size_lo << ".."
         << std::left << std::setw(6) << r.gen.size_hi << std::right << std::setw(7) << r.gen.height_lo
         << ".." << std::left << std::setw(6) << r.gen.height_hi << std::right << std::setw(10)
         << r.density_pct << std::setprecision(0) << std::setw(8) << r.target_pct << std::setprecision(2)
         << std::setw(10) << r.expected_pct << " (" << std::setw(4) << r.expected_sd_pct << ")"
         << std::setw(9) << r.eval_layouts_fixed_up << "/" << def.expectation_seeds << std::setprecision(3)
         << std::setw(9) << r.min_corridor << std::setw(7) << (r.paths_ok ? "ok" : "FAIL") << std::setw(7)
         << r.evaluations << "  " << table << (r.ok ? "" : "  NOT SOLVED") << "\n";
    std::cout << line.str() << std::flush;
  }
  if (!o.out.empty()) {
    std::ofstream f(o.out);
    if (!f) throw std::runtime_error("cannot write " + o.out);
    f << tune::tuned_maps_yaml(def, results);
    std::cout << "wrote " << o.out << "\n";
  }
  if (o.cpp) std::cout << tune::tuned_maps_cpp(results);
  if (!o.update_table.empty()) {
    if (!table_geometry)
      throw UsageError("tune map: --update-table needs the default geometry (the table is only used there)");
    update_table_file(o.update_table, tune::tuned_maps_cpp(results));
    std::cout << "updated the table in " << o.update_table << "\n";
  }
  return all_ok ? kExitOk : kExitFailure;
}

// ------------------------------------------------------------- tune reward

struct RewardOptions {
  ConfigOptions cfg;
  int trials = 12;
  long updates = 5;
  int episodes = 2;
  std::string maps = "unseen";
  std::string log = "runs/tune_reward/trials.jsonl";
  std::string dir;  // trial run dirs; default: the log's directory
  std::vector<std::string> bounds;
  double collision_weight = 0.01;
  double min_w_free = 0.05;
  double step = 0.15;
  bool quiet = false;
};

// The policy as it flies: its blob in one runtime context per drone, mean actions (as `dtppo eval`).
eval::EvalPolicy runtime_policy(const trainer::Model<float>& model, const sim::SimDef& sim, int drones) {
  policy::BundleDef b;
  b.decision_hz = sim.flight.rates.decision_hz;
  b.speed_limit = sim.flight.speed_limit;
  b.action_mapping = static_cast<std::uint32_t>(sim.flight.action_mapping);
  auto pol = std::make_shared<policy::RuntimePolicy>(policy::export_blob(model, b), drones,
                                                     static_cast<std::uint32_t>(model.config().obs_dim),
                                                     b.decision_hz);
  eval::EvalPolicy p;
  p.reset = [pol](int first, int n) {
    for (int e = first; e < first + n; ++e) pol->reset(e);
  };
  const int F = (1 + sim::kNeighbours) * sim::slot_dim(model.config().obs_dim - sim::kObsRangeScan);
  p.act = [pol, F](int first, int n, const double* f, double* a) {
    for (int i = 0; i < n; ++i) {
      float out[4];
      pol->step(first + i, f + static_cast<std::size_t>(i) * F, out);
      for (int j = 0; j < 4; ++j) a[4 * i + j] = out[j];
    }
  };
  return p;
}

std::string fixed_double(double v) {
  std::ostringstream o;
  o << std::setprecision(17) << v;
  return o.str();
}

int run_tune_reward(const RewardOptions& o) {
  if (o.trials <= 0)
    throw UsageError("tune reward: --trials must be positive (got " + std::to_string(o.trials) + ")");
  if (o.updates <= 0)
    throw UsageError("tune reward: --updates must be positive (got " + std::to_string(o.updates) + ")");
  if (o.episodes <= 0)
    throw UsageError("tune reward: --episodes must be positive (got " + std::to_string(o.episodes) + ")");
  ConfigOptions copts = o.cfg;
  if (copts.files.empty()) {
    if (!std::filesystem::exists("configs/quick.yaml"))
      throw UsageError("tune reward: give --config (configs/quick.yaml is not in this directory)");
    copts.files.push_back("configs/quick.yaml");
  }
  for (const auto& f : copts.files)
    if (!std::filesystem::exists(f)) throw UsageError("tune reward: no such config: " + f);
  bool printed = false;
  config::Config base = load_config(copts, &printed);
  if (printed) return kExitOk;

  tune::RewardSearchDef def = tune::DefaultRewardSearchDef();
  def.trials = o.trials;
  def.collision_weight = o.collision_weight;
  def.min_w_free = o.min_w_free;
  def.initial_step = o.step;
  def.log_path = o.log;
  const auto& names = tune::reward_search_names();
  for (const auto& b : o.bounds) {
    const auto eq = b.find('='), colon = b.find(':');
    if (eq == std::string::npos || colon == std::string::npos || colon < eq)
      throw UsageError("tune reward: --bounds wants name=lo:hi, got '" + b + "'");
    const std::string name = b.substr(0, eq);
    const auto it = std::find(names.begin(), names.end(), name);
    if (it == names.end())
      throw UsageError("tune reward: unknown bound '" + name +
                       "' (w_trans, w_col, free_reward, free_distance)");
    const auto i = static_cast<std::size_t>(it - names.begin());
    try {
      std::size_t used = 0;
      const std::string lo = b.substr(eq + 1, colon - eq - 1), hi = b.substr(colon + 1);
      def.lo[i] = std::stod(lo, &used);
      if (used != lo.size()) throw std::invalid_argument(lo);
      def.hi[i] = std::stod(hi, &used);
      if (used != hi.size()) throw std::invalid_argument(hi);
    } catch (const std::logic_error&) {
      throw UsageError("tune reward: --bounds " + b + ": lo and hi must be numbers");
    }
  }
  // The paper's weights as the start; r_free and the distance from the config.
  def.start.w_trans = 0.45;
  def.start.w_col = 0.30;
  def.start.w_free = 0.25;
  def.start.free_reward = base.get_double("sim.reward.free_reward");
  def.start.free_distance = base.get_double("sim.reward.free_distance");
  try {
    tune::validate(def);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }

  // Held-out maps, budgets and everything else the trials depend on.
  eval::EvalDef edef;
  {
    const ppo::TrainDef probe = train_def_from_config(base);  // validates the config before any trial
    edef.sim = probe.sim;
    edef.map_base = probe.map_base;
    edef.threads = probe.threads;
  }
  if (o.maps == "unseen")
    edef.maps = base.get_strings("sim.map.test");
  else if (o.maps == "seen")
    edef.maps = base.get_strings("sim.map.train");
  else
    edef.maps = split_list(o.maps);
  if (edef.maps.empty()) throw UsageError("tune reward: no held-out maps");
  for (const auto& m : edef.maps) (void)sim::preset_map(m, edef.map_base);  // a bad name fails now
  edef.episodes = o.episodes;
  config::Config fp_cfg = base;
  fp_cfg.set("run.dir=-");
  std::ostringstream fp;
  fp << fp_cfg.to_json() << "\nupdates " << o.updates << "\nepisodes " << o.episodes << "\nmaps";
  for (const auto& m : edef.maps) fp << ' ' << m;
  def.fingerprint = fp.str();

  const std::filesystem::path log_dir = std::filesystem::path(o.log).parent_path();
  const std::filesystem::path dir =
      o.dir.empty() ? (log_dir.empty() ? "." : log_dir) : std::filesystem::path(o.dir);
  std::filesystem::create_directories(dir);
  if (!log_dir.empty()) std::filesystem::create_directories(log_dir);
  // One search per directory: its trial_NNN run directories and the log have one writer (a second
  // search into the same place is refused; the kernel drops the lock however this process ends).
  RunLock lock(dir.string());

  const tune::TrialFn trial = [&](const tune::RewardParams& p, int index) {
    config::Config cfg = base;
    cfg.set("sim.reward.w_trans=" + fixed_double(p.w_trans));
    cfg.set("sim.reward.w_col=" + fixed_double(p.w_col));
    cfg.set("sim.reward.w_free=" + fixed_double(p.w_free));
    cfg.set("sim.reward.free_reward=" + fixed_double(p.free_reward));
    cfg.set("sim.reward.free_distance=" + fixed_double(p.free_distance));
    cfg.set("train.updates=" + std::to_string(o.updates));  // the schedule spans the trial
    char sub[32];
    std::snprintf(sub, sizeof sub, "trial_%03d", index);
    const auto run_dir = dir / sub;
    cfg.set("run.dir=" + run_dir.string());
    const ppo::TrainDef tdef = train_def_from_config(cfg);
    tune::TrialMetrics m;
    m.seed = tdef.seed;
    std::filesystem::create_directories(run_dir);
    std::ofstream(run_dir / "config.yaml") << cfg.to_yaml();
    ppo::PpoTrainer trainer(tdef);
    double seconds = 0;
    try {
      while (trainer.updates_done() < o.updates) {
        const ppo::UpdateStats s = trainer.run_update();
        seconds += s.seconds_total;
        m.train_success_rate = s.success_rate;
        m.train_mean_reward = s.mean_reward;
      }
    } catch (const ppo::NonFiniteError& e) {
      std::cerr << "tune reward: trial " << index << ": training stopped: " << e.what() << "\n";
      m.failed = true;
      m.seconds = seconds;
      return m;
    }
    trainer.save((run_dir / "checkpoint.safetensors").string());
    eval::EvalDef e = edef;
    e.sim = tdef.sim;  // the trial's own reward weights (the metrics themselves are unweighted)
    const auto t0 = std::chrono::steady_clock::now();
    const auto res =
        eval::evaluate(e, [&](int drones, int) { return runtime_policy(trainer.model(), tdef.sim, drones); });
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    int arrived = 0;
    double ttg = 0;
    for (const auto& r : res) {
      m.success_rate += r.success_rate / static_cast<double>(res.size());
      m.abs_r_col += r.abs_r_col / static_cast<double>(res.size());
      m.r_trans += r.r_trans / static_cast<double>(res.size());
      m.r_free += r.r_free / static_cast<double>(res.size());
      m.reward += r.reward / static_cast<double>(res.size());
      if (r.time_to_goal >= 0) {
        ttg += r.time_to_goal;
        ++arrived;
      }
    }
    m.time_to_goal = arrived > 0 ? ttg / arrived : -1;
    m.seconds = seconds;
    return m;
  };

  std::cerr << "tune reward: COBYLA over w_trans, w_col (w_free = 1 - both), free_reward, free_distance; "
            << def.trials << " trials of " << o.updates << " updates, scored on " << edef.maps.size()
            << " held-out maps x " << o.episodes << " episodes; log " << o.log << "\n";
  const auto r = tune::run_reward_search(def, trial, o.quiet ? nullptr : &std::cerr);
  if (r.best < 0) throw std::runtime_error("tune reward: no trial finished");
  std::cerr << "tune reward: " << r.replayed << " trial(s) replayed from the log, "
            << r.trials.size() - static_cast<std::size_t>(r.replayed) << " trained\n";
  const auto& best = r.trials[static_cast<std::size_t>(r.best)];
  const auto& paper = r.trials[0];  // COBYLA starts at x0: the paper's weights
  std::cout << "tune reward: " << r.trials.size() << " trials (" << r.replayed << " from the log), "
            << r.stop_reason << "\n";
  std::cout << std::fixed << std::setprecision(4);
  std::cout << "parameter        best    paper (trial 0)\n";
  std::cout << "w_trans       " << std::setw(7) << best.params.w_trans << "    " << paper.params.w_trans
            << "\n";
  std::cout << "w_col         " << std::setw(7) << best.params.w_col << "    " << paper.params.w_col << "\n";
  std::cout << "w_free        " << std::setw(7) << best.params.w_free << "    " << paper.params.w_free
            << "\n";
  std::cout << "free_reward   " << std::setw(7) << best.params.free_reward << "    "
            << paper.params.free_reward << "\n";
  std::cout << "free_distance " << std::setw(7) << best.params.free_distance << "    "
            << paper.params.free_distance << "\n";
  std::cout << "score         " << std::setw(7) << best.score << "    " << paper.score << "   (trial "
            << best.index << " best)\n";
  std::cout << "success       " << std::setw(6) << std::setprecision(1) << 100 * best.metrics.success_rate
            << "%    " << 100 * paper.metrics.success_rate << "%\n";
  std::cout << "collisions    " << std::setw(7) << std::setprecision(2) << best.metrics.abs_r_col << "    "
            << paper.metrics.abs_r_col << "   (contact steps per drone per episode)\n";
  std::cout << "(one training seed per trial: differences within the seed-to-seed spread are noise)\n";
  return kExitOk;
}

}  // namespace

void add_tune_command(CLI::App& app, Runner& run) {
  auto* cmd = app.add_subcommand("tune", "Ceres/NLopt tuning: sysid (drone model), map (generator), reward");
  cmd->require_subcommand(1);
  auto* sysid =
      cmd->add_subcommand("sysid", "fit mass-normalised thrust, yaw drag and inertia to a flight log");
  auto o = std::make_shared<SysidOptions>();
  sysid->add_option("--log", o->log, "flight log in the `dtppo sim trace` CSV format")->required();
  sysid->add_option("-o,--out", o->out, "write the fitted drone model as YAML (sim.drone.* keys)");
  sysid->add_option("--ctrl-hz", o->ctrl_hz, "control rate of the log (rows per second)")
      ->capture_default_str();
  sysid->add_option("--physics-hz", o->physics_hz, "physics rate of the model")->capture_default_str();
  sysid->add_option("--mass", o->mass, "measured mass in kg (pinned; default: CF2X 0.027)");
  sysid->add_option("--fit", o->fit, "parameters to fit: kf km ixx iyy izz (mass only with kf pinned)")
      ->delimiter(',')
      ->capture_default_str();
  sysid->add_option("--iterations", o->iterations, "Ceres iteration budget")->capture_default_str();
  sysid->callback([&run, o] { run = [o] { return run_sysid(*o); }; });

  auto* map = cmd->add_subcommand(
      "map", "NLopt COBYLA: obstacle count and size distribution per preset that hit its density as drawn");
  auto m = std::make_shared<MapOptions>();
  add_config_options(map, m->cfg);
  map->add_option("--maps", m->maps, "all, train, test, or preset names (comma-separated)")
      ->capture_default_str();
  map->add_option("-o,--out", m->out, "write the tuned parameters and figures as YAML");
  map->add_flag("--cpp", m->cpp, "print the rows of the C++ table in sim/map_presets.cpp");
  map->add_option("--update-table", m->update_table,
                  "rewrite the table rows in this file (sim/map_presets.cpp) with the result");
  map->add_option("--evals", m->evals, "COBYLA evaluations per (count, pillars)")->capture_default_str();
  map->add_option("--tolerance", m->tolerance, "density tolerance at the preset's seed (pp)")
      ->capture_default_str();
  map->add_option("--seeds", m->seeds, "eval layouts in the expected-density term")->capture_default_str();
  map->callback([&run, m] { run = [m] { return run_tune_map(*m); }; });

  auto* reward = cmd->add_subcommand(
      "reward",
      "NLopt COBYLA over the reward weights: each trial a short training run scored on held-out maps");
  auto r = std::make_shared<RewardOptions>();
  add_config_options(reward, r->cfg);
  reward->add_option("--trials", r->trials, "budget: training runs (resumed runs count the logged ones)")
      ->capture_default_str();
  reward->add_option("--updates", r->updates, "PPO updates per trial")->capture_default_str();
  reward->add_option("--episodes", r->episodes, "eval episodes per held-out map")->capture_default_str();
  reward->add_option("--maps", r->maps, "held-out maps: unseen (sim.map.test), seen, or names")
      ->capture_default_str();
  reward->add_option("--log", r->log, "trial log (JSONL, plus <log>.csv); an existing one is resumed")
      ->capture_default_str();
  reward->add_option("--dir", r->dir, "where the trial runs go (default: the log's directory)");
  reward->add_option("--bounds", r->bounds, "name=lo:hi for w_trans, w_col, free_reward, free_distance")
      ->delimiter(',');
  reward
      ->add_option("--collision-weight", r->collision_weight,
                   "score = success rate - this x collision steps per drone per episode")
      ->capture_default_str();
  reward->add_option("--min-w-free", r->min_w_free, "constraint: w_free = 1 - w_trans - w_col >= this")
      ->capture_default_str();
  reward->add_option("--step", r->step, "COBYLA's first step as a fraction of each range")
      ->capture_default_str();
  reward->add_flag("--quiet", r->quiet, "no per-trial progress line");
  reward->callback([&run, r] { run = [r] { return run_tune_reward(*r); }; });
}

}  // namespace dtppo::cli
