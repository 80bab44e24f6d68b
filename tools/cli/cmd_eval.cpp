// `dtppo eval CKPT... --maps unseen|seen|NAMES --episodes K`: zero-shot
// evaluation through the runtime (the blob that would fly), the paper's Table 1
// as Markdown (stdout) and CSV. Baselines: --baseline random (uniform actions)
// or straight (full speed at the goal, blind). The sim settings come from the
// first checkpoint's stored config, so a policy is flown as it was trained.
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>

#include "command.h"
#include "eval/evaluate.h"
#include "model/checkpoint.h"
#include "policy/blob_export.h"
#include "policy/runtime_policy.h"
#include "sim/observation_layout.h"
#include "sim_config.h"

namespace dtppo::cli {
namespace {

struct EvalOptions {
  ConfigOptions cfg;
  std::vector<std::string> checkpoints;
  std::vector<std::string> names;      // method names, one per checkpoint
  std::vector<std::string> baselines;  // random, straight
  std::string maps = "unseen";
  int episodes = 4;
  std::string csv;
  std::string trace;
};

std::vector<std::string> map_list(const config::Config& cfg, const std::string& spec) {
  if (spec == "unseen") return cfg.get_strings("sim.map.test");
  if (spec == "seen") return cfg.get_strings("sim.map.train");
  std::vector<std::string> out;
  std::string cur;
  for (char c : spec + ",") {
    if (c == ',') {
      if (!cur.empty()) out.push_back(cur);
      cur.clear();
    } else {
      cur.push_back(c);
    }
  }
  return out;
}

// The checkpoint as it flies: its blob in one runtime context per drone, mean actions.
eval::EvalPolicy checkpoint_policy(const trainer::Checkpoint& c, int drones) {
  policy::BundleDef b;
  b.decision_hz = c.meta.decision_hz;
  b.speed_limit = c.meta.speed_limit;
  auto pol = std::make_shared<policy::RuntimePolicy>(policy::export_blob(c.model, b), drones,
                                                     static_cast<std::uint32_t>(c.model.config().obs_dim),
                                                     b.decision_hz);
  eval::EvalPolicy p;
  p.reset = [pol](int first, int n) {
    for (int e = first; e < first + n; ++e) pol->reset(e);
  };
  const int slot = sim::slot_dim(c.model.config().obs_dim - sim::kObsRangeScan);
  const int F = (1 + sim::kNeighbours) * slot;
  p.act = [pol, F](int first, int n, const double* f, double* a) {
    for (int i = 0; i < n; ++i) {
      float out[4];
      pol->step(first + i, f + static_cast<std::size_t>(i) * F, out);
      for (int j = 0; j < 4; ++j) a[4 * i + j] = out[j];
    }
  };
  return p;
}

// Uniform random actions from a per-drone stream (deterministic, thread-count independent).
eval::EvalPolicy random_policy(int drones, std::uint64_t seed) {
  auto state = std::make_shared<std::vector<std::uint64_t>>(static_cast<std::size_t>(drones));
  eval::EvalPolicy p;
  p.reset = [state, seed](int first, int n) {
    for (int e = first; e < first + n; ++e)
      (*state)[static_cast<std::size_t>(e)] = seed * 1000003u + static_cast<std::uint64_t>(e);
  };
  p.act = [state](int first, int n, const double*, double* a) {
    for (int i = 0; i < n; ++i) {
      auto& s = (*state)[static_cast<std::size_t>(first + i)];
      for (int j = 0; j < 4; ++j) {
        s = s * 6364136223846793005ull + 1442695040888963407ull;  // PCG-style LCG step
        a[4 * i + j] = static_cast<double>(s >> 11) * 0x1.0p-53 * 2.0 - 1.0;
      }
    }
  };
  return p;
}

// Full speed straight at the goal (goal - position is the first 3 observation entries), blind to obstacles.
eval::EvalPolicy straight_policy(int feature_dim) {
  eval::EvalPolicy p;
  p.reset = [](int, int) {};
  p.act = [feature_dim](int, int n, const double* f, double* a) {
    for (int i = 0; i < n; ++i) {
      const double* o = f + static_cast<std::size_t>(i) * feature_dim + sim::kSlotObs;
      for (int j = 0; j < 3; ++j) a[4 * i + j] = o[sim::kObsGoalRel + j];
      a[4 * i + 3] = 1.0;
    }
  };
  return p;
}

int run_eval(const EvalOptions& o) {
  if (o.checkpoints.empty() && o.baselines.empty()) throw UsageError("eval: give a checkpoint or --baseline");
  if (!o.names.empty() && o.names.size() != o.checkpoints.size())
    throw UsageError("eval: --names needs one name per checkpoint");
  if (o.episodes <= 0) throw UsageError("eval: --episodes must be positive");
  std::vector<trainer::Checkpoint> ckpts;
  for (const auto& path : o.checkpoints) {
    if (!std::filesystem::exists(path)) throw UsageError("eval: no such checkpoint: " + path);
    ckpts.push_back(trainer::load_checkpoint(path));
  }
  config::Config cfg(config::toolkit_schema());
  if (!ckpts.empty() && !ckpts[0].meta.config_json.empty())
    cfg.merge_yaml(ckpts[0].meta.config_json, o.checkpoints[0]);
  for (const auto& f : o.cfg.files) cfg.merge_file(f);
  for (const auto& s : o.cfg.overrides) cfg.set(s);
  if (o.cfg.print) {
    std::cout << cfg.to_yaml();
    return kExitOk;
  }
  eval::EvalDef def;
  def.sim = sim_def_from_config(cfg);
  def.map_base = map_base_from_config(cfg);
  def.maps = map_list(cfg, o.maps);
  def.episodes = o.episodes;
  def.threads = static_cast<int>(cfg.get_int("threads"));

  std::vector<eval::MethodResults> methods;
  for (std::size_t i = 0; i < ckpts.size(); ++i) {
    const std::string name = o.names.empty()
                                 ? std::filesystem::path(o.checkpoints[i]).parent_path().filename().string()
                                 : o.names[i];
    std::cerr << "eval: " << name << " on " << def.maps.size() << " maps x " << def.episodes << " episodes\n";
    const auto& c = ckpts[i];
    def.trace_csv = i == 0 ? o.trace : std::string();
    methods.push_back({name.empty() ? o.checkpoints[i] : name,
                       eval::evaluate(def, [&](int drones, int) { return checkpoint_policy(c, drones); })});
  }
  def.trace_csv.clear();
  for (const auto& b : o.baselines) {
    std::cerr << "eval: baseline " << b << "\n";
    if (b == "random")
      methods.push_back({"random", eval::evaluate(def, [&](int drones, int) {
                           return random_policy(drones, static_cast<std::uint64_t>(cfg.get_int("seed")));
                         })});
    else if (b == "straight")
      methods.push_back({"straight", eval::evaluate(def, [&](int, int fd) { return straight_policy(fd); })});
    else
      throw UsageError("eval: --baseline must be random or straight, got '" + b + "'");
  }
  std::cout << eval::table_markdown(methods);
  if (!o.csv.empty()) {
    std::ofstream f(o.csv);
    if (!f) throw std::runtime_error("cannot write " + o.csv);
    f << eval::table_csv(methods);
  }
  return kExitOk;
}

}  // namespace

void add_eval_command(CLI::App& app, Runner& run) {
  auto* cmd =
      app.add_subcommand("eval", "evaluate checkpoints on unseen or seen maps; prints the paper's Table 1");
  auto o = std::make_shared<EvalOptions>();
  add_config_options(cmd, o->cfg);
  cmd->add_option("checkpoints", o->checkpoints, "checkpoint files (.safetensors), one method each");
  cmd->add_option("--names", o->names, "method names, one per checkpoint (default: the run directory)")
      ->delimiter(',');
  cmd->add_option("--baseline", o->baselines, "also evaluate a baseline: random | straight")->delimiter(',');
  cmd->add_option("--maps", o->maps, "unseen | seen | comma-separated preset names")->capture_default_str();
  cmd->add_option("--episodes", o->episodes, "episodes (distinct layouts) per map")->capture_default_str();
  cmd->add_option("--csv", o->csv, "also write the table as CSV");
  cmd->add_option("--trace", o->trace,
                  "write the first checkpoint's paths on the first map (for sim render)");
  cmd->callback([&run, o] { run = [o] { return run_eval(*o); }; });
}

}  // namespace dtppo::cli
