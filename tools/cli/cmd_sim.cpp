// `dtppo sim`: simulator tools. `trace` flies one drone under an actions CSV
// (the gym-pybullet-drones golden layout), `render` draws a map to PNG, `run`
// flies a baseline policy on a map and prints the paper's per-episode metrics.
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>

#include "command.h"
#include "file_guard.h"
#include "sim/env_step.h"
#include "sim/flight_trace.h"
#include "sim/map_generator.h"
#include "sim/rng.h"
#include "sim_config.h"
#include "sim_render.h"

namespace dtppo::cli {
namespace {

constexpr int kFromConfig = -2147483647;

struct SimOptions {
  ConfigOptions config;
  // trace
  std::string actions, out, init = "0,0,1";
  int ctrl_hz = 0;
  // render / run
  std::string map, trace;
  int drones = kFromConfig, episodes = 1;  // drones: kFromConfig = sim.drones
  std::string policy = "straight";
  long long seed = -1;
  std::string trace_out;
};

Eigen::Vector3d parse_xyz(const std::string& s) {
  Eigen::Vector3d v;
  std::stringstream ss(s);
  std::string part;
  for (int i = 0; i < 3; ++i) {
    if (!std::getline(ss, part, ',')) throw UsageError("--init must be x,y,z, got '" + s + "'");
    try {
      v[i] = std::stod(part);
    } catch (const std::exception&) {
      throw UsageError("--init must be x,y,z, got '" + s + "'");
    }
  }
  if (std::getline(ss, part, ',')) throw UsageError("--init must be x,y,z, got '" + s + "'");
  return v;
}

int run_trace(const SimOptions& o, const config::Config& cfg) {
  refuse_overwriting_input("sim trace --out", o.out, {o.actions});
  sim::FlightDef f = sim::DefaultFlightDef();
  f.rates.physics_hz = static_cast<int>(cfg.get_int("sim.physics_hz"));
  f.rates.ctrl_hz = o.ctrl_hz > 0 ? o.ctrl_hz : static_cast<int>(cfg.get_int("sim.ctrl_hz"));
  f.rates.decision_hz = f.rates.ctrl_hz;
  f.speed_limit = cfg.get_double("sim.speed_limit");
  f.action_mapping = action_mapping_from_config(cfg);
  std::ifstream in(o.actions);
  if (!in) throw UsageError("sim trace: cannot open actions '" + o.actions + "'");
  const auto actions = sim::read_actions_csv(in, o.actions);
  const auto rows = sim::fly_trace(f, actions, parse_xyz(o.init));
  std::ofstream out(o.out);
  if (!out) throw UsageError("sim trace: cannot write '" + o.out + "'");
  sim::write_trace_csv(out, rows);
  std::cerr << "sim trace: " << rows.size() << " control steps at " << f.rates.ctrl_hz << " Hz -> " << o.out
            << "\n";
  return kExitOk;
}

// A trace CSV: `dtppo eval --trace` (drone,t,x,y,z,goal_x,goal_y,goal_z[,contact]), `sim run --trace`
// (drone,step,x,y,z) or a single-drone `sim trace` (x,y,z).
std::vector<DronePath> read_paths(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw UsageError("sim render: cannot open trace '" + path + "'");
  std::string header;
  std::getline(in, header);
  in.seekg(0);
  const auto has = [&](const char* col) {
    return ("," + header + ",").find(std::string(",") + col + ",") != std::string::npos;
  };
  const bool multi = has("drone"), goal = has("goal_x"), contact = has("contact");
  std::vector<std::string> cols;
  if (multi) cols.push_back("drone");
  cols.insert(cols.end(), {"x", "y", "z"});
  if (goal) cols.insert(cols.end(), {"goal_x", "goal_y", "goal_z"});
  if (contact) cols.push_back("contact");
  const auto rows = sim::read_csv_columns(in, cols, path);
  std::map<int, DronePath> by_drone;
  for (const auto& r : rows) {
    const int k = multi ? static_cast<int>(r[0]) : 0;
    size_t c = multi ? 1 : 0;
    DronePath& p = by_drone[k];
    p.drone = k;
    p.pos.emplace_back(r[c], r[c + 1], r[c + 2]);
    c += 3;
    if (goal) {
      p.has_goal = true;
      p.goal = Eigen::Vector3d(r[c], r[c + 1], r[c + 2]);
      c += 3;
    }
    if (contact) p.contact.push_back(r[c] != 0.0);
  }
  std::vector<DronePath> paths;
  for (auto& [k, p] : by_drone) paths.push_back(std::move(p));
  return paths;
}

int run_render(const SimOptions& o, const config::Config& cfg) {
  refuse_overwriting_input("sim render --out", o.out, {o.trace});
  sim::MapDef md = map_from_config(cfg, o.map);
  if (o.drones != kFromConfig) md.drones = o.drones;
  const sim::Map m = sim::generate_map(md);
  const auto paths = o.trace.empty() ? std::vector<DronePath>{} : read_paths(o.trace);
  render_map_png(m, paths, o.out);
  std::cerr << "sim render: " << o.map << " (" << m.obstacles.size() << " obstacles, density " << std::fixed
            << std::setprecision(2) << 100 * m.density << "%) -> " << o.out << "\n";
  return kExitOk;
}

void straight_actions(const sim::WorldModel& m, const sim::EnvData& d, std::vector<double>& a) {
  for (int i = 0; i < m.drones(); ++i) {
    const auto u = static_cast<size_t>(i);
    const Eigen::Vector3d g = d.goals[u] - d.drones[u].state.pos;
    for (int k = 0; k < 3; ++k) a[4 * u + static_cast<size_t>(k)] = g[k];
    a[4 * u + 3] = 1.0;
  }
}

int run_run(const SimOptions& o, const config::Config& cfg) {
  if (o.policy != "straight" && o.policy != "random")
    throw UsageError("sim run: --policy must be straight or random, got '" + o.policy + "'");
  if (o.episodes < 1) throw UsageError("sim run: --episodes must be >= 1");
  const sim::SimDef def = sim_def_from_config(cfg);
  sim::MapDef md = map_from_config(cfg, o.map);
  if (o.drones != kFromConfig) md.drones = o.drones;
  const sim::WorldModel model(def, sim::generate_map(md));
  sim::EnvData d = sim::make_env_data(model);
  std::vector<double> a(static_cast<size_t>(4 * model.drones()), 0.0);
  const auto seed = static_cast<std::uint64_t>(o.seed >= 0 ? o.seed : cfg.get_int("seed"));
  const auto& r = def.flight.rates;
  std::cout << "map " << o.map << ": scene " << sim::scene_name(md.scene) << ", density " << std::fixed
            << std::setprecision(2) << 100 * model.map().density << "%, " << model.map().obstacles.size()
            << " obstacles, arena " << std::setprecision(1) << md.arena.size_x << "x" << md.arena.size_y
            << "x" << md.arena.size_z << " m; " << model.drones() << " drones; policy " << o.policy << "; "
            << r.physics_hz << "/" << r.ctrl_hz << "/" << r.decision_hz << " Hz; "
            << (def.episode.response == sim::CollisionResponse::Bounce ? "bounce" : "terminate") << "\n";
  std::cout
      << "per-drone averages: r_trans = sum of r_trans, |r_col| = sum of |r_col|, r_free = sum of r_free\n";
  std::cout << "episode  steps  sim_s    r_trans    |r_col|    r_free     reward  success  ttg_s\n";
  std::ofstream trace;
  if (!o.trace_out.empty()) {
    trace.open(o.trace_out);
    if (!trace) throw UsageError("sim run: cannot write '" + o.trace_out + "'");
    trace << "drone,step,x,y,z\n" << std::setprecision(6);
  }
  sim::EpisodeMetrics sum;
  double ttg_sum = 0;
  int ttg_n = 0;
  auto row = [](const char* label, int steps, double secs, const sim::EpisodeMetrics& e) {
    std::cout << std::setw(7) << label << std::setw(7) << steps << std::fixed << std::setprecision(2)
              << std::setw(7) << secs << std::setprecision(3) << std::setw(11) << e.mean_r_trans
              << std::setw(11) << e.mean_abs_r_col << std::setw(10) << e.mean_r_free << std::setw(11)
              << e.mean_reward << std::setw(9) << std::setprecision(3) << e.success_rate << std::setw(7)
              << std::setprecision(2);
    if (e.mean_time_to_goal >= 0)
      std::cout << e.mean_time_to_goal << "\n";
    else
      std::cout << "-"
                << "\n";
  };
  for (int ep = 0; ep < o.episodes; ++ep) {
    sim::env_reset(model, d, seed * 1000003ull + static_cast<std::uint64_t>(ep));
    sim::Rng rng(seed * 1000003ull + static_cast<std::uint64_t>(ep));
    auto log = [&] {
      if (ep != 0 || !trace.is_open()) return;
      for (int i = 0; i < model.drones(); ++i) {
        const auto& p = d.drones[static_cast<size_t>(i)].state.pos;
        trace << i << "," << d.step << "," << p[0] << "," << p[1] << "," << p[2] << "\n";
      }
    };
    log();
    while (!d.done) {
      if (o.policy == "straight")
        straight_actions(model, d, a);
      else
        for (auto& x : a) x = rng.uniform(-1, 1);
      sim::env_step(model, d, a.data());
      log();
    }
    const sim::EpisodeMetrics& e = d.metrics;
    row(std::to_string(ep + 1).c_str(), e.steps, e.steps / static_cast<double>(r.decision_hz), e);
    sum.steps += e.steps;
    sum.mean_r_trans += e.mean_r_trans;
    sum.mean_abs_r_col += e.mean_abs_r_col;
    sum.mean_r_free += e.mean_r_free;
    sum.mean_reward += e.mean_reward;
    sum.success_rate += e.success_rate;
    if (e.mean_time_to_goal >= 0) {
      ttg_sum += e.mean_time_to_goal * e.success_rate;
      ttg_n += 1;
    }
  }
  const double k = o.episodes;
  sim::EpisodeMetrics mean = sum;
  mean.mean_r_trans /= k;
  mean.mean_abs_r_col /= k;
  mean.mean_r_free /= k;
  mean.mean_reward /= k;
  mean.success_rate /= k;
  // Time to goal averaged over every drone that arrived, in any episode.
  mean.mean_time_to_goal = mean.success_rate > 0 ? ttg_sum / (mean.success_rate * k) : -1;
  (void)ttg_n;
  row("mean", static_cast<int>(sum.steps / k), sum.steps / k / r.decision_hz, mean);
  return kExitOk;
}

// Library errors for bad definitions become usage errors (exit 2, one line).
template <typename F>
int guarded(F f) {
  try {
    return f();
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
}

}  // namespace

void add_sim_command(CLI::App& app, Runner& run) {
  auto* cmd = app.add_subcommand("sim", "simulator tools: trace a flight, render a map, run a baseline");
  auto o = std::make_shared<SimOptions>();  // outlives parsing: the runner reads it

  auto* trace =
      cmd->add_subcommand("trace", "fly one drone from rest under an actions CSV; write the trace CSV");
  add_config_options(trace, o->config);
  trace
      ->add_option("--actions", o->actions,
                   "CSV with columns act_x,act_y,act_z,act_m (one row per control step)")
      ->required();
  trace->add_option("--ctrl-hz", o->ctrl_hz, "control rate (Hz); default sim.ctrl_hz");
  trace->add_option("--init", o->init, "start position x,y,z (m)");
  trace->add_option("-o,--out", o->out, "output trace CSV (gym-pybullet-drones golden columns)")->required();

  auto* render = cmd->add_subcommand("render", "draw a map (top and side view) to PNG");
  add_config_options(render, o->config);
  render->add_option("--map", o->map, "map preset, e.g. I-10, III-50-test")->required();
  render->add_option("--drones", o->drones, "drones (default sim.drones)");
  render->add_option("--trace", o->trace, "CSV with x,y,z (and optionally drone) columns to draw as paths");
  render->add_option("-o,--out", o->out, "output PNG")->required();

  auto* runc = cmd->add_subcommand("run", "fly a baseline policy on a map and print the per-episode metrics");
  add_config_options(runc, o->config);
  runc->add_option("--map", o->map, "map preset, e.g. I-10, III-50-test")->required();
  runc->add_option("--drones", o->drones, "drones (default sim.drones)");
  runc->add_option("--episodes", o->episodes, "episodes (default 1)");
  runc->add_option("--policy", o->policy, "straight (to the goal at full speed) | random (uniform actions)");
  runc->add_option("--seed", o->seed, "seed of the random policy (default: config seed)")
      ->check(CLI::Range(0LL, 1000000000000000000LL));
  runc->add_option("--trace-out", o->trace_out, "write the first episode's drone positions (CSV) for render");

  auto select = [&run, o](int (*fn)(const SimOptions&, const config::Config&)) {
    run = [o, fn] {
      bool printed = false;
      const config::Config cfg = load_config(o->config, &printed);
      if (printed) return kExitOk;
      return guarded([&] { return fn(*o, cfg); });
    };
  };
  trace->callback([select] { select(run_trace); });
  render->callback([select] { select(run_render); });
  runc->callback([select] { select(run_run); });
  // Not require_subcommand(): an unknown flag should be reported as such.
  cmd->callback([cmd, &run] {
    if (cmd->get_subcommands().empty())
      run = []() -> int {
        throw UsageError("sim: choose a subcommand: trace, render or run (see dtppo sim --help)");
      };
  });
}

}  // namespace dtppo::cli
