// `dtppo train`: PPO co-training (trainer/ppo). Progress on stderr, metrics to
// <run>/metrics.csv and <run>/metrics.jsonl every update, the checkpoint to
// <run>/checkpoint.safetensors every train.checkpoint_every updates (atomic).
// `--resume RUN_DIR` continues from the checkpoint with the config stored in it.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "command.h"
#include "learning_curves.h"
#include "model/checkpoint.h"
#include "ppo/ppo_trainer.h"
#include "train_config.h"

namespace dtppo::cli {
namespace {

struct TrainOptions {
  ConfigOptions cfg;
  std::string resume;  // run directory
  long updates = 0;    // 0: train.updates
  bool quiet = false;
  bool plot = false;  // <run>/curves.png after the run
};

const char* kCsvHeader =
    "update,env_steps,episodes,mean_reward,success_rate,cf_success_rate,crash_rate,r_trans,abs_r_col,r_free,"
    "actor_loss,critic_loss,"
    "pred_loss,entropy,approx_kl,clip_fraction,grad_norm,explained_variance,lr,seconds,seconds_sim,"
    "seconds_policy,seconds_forward,seconds_backward,seconds_optim,rollout_mu_gap,imitation_coef,imitation_"
    "loss,"
    "seconds_teacher";

std::string csv_row(const ppo::UpdateStats& s) {
  std::ostringstream o;
  o << std::setprecision(9) << s.update << ',' << s.env_steps << ',' << s.episodes << ',' << s.mean_reward
    << ',' << s.success_rate << ',' << s.cf_success_rate << ',' << s.crash_rate << ',' << s.r_trans << ','
    << s.abs_r_col << ',' << s.r_free << ',' << s.actor_loss << ',' << s.critic_loss << ',' << s.pred_loss
    << ',' << s.entropy << ',' << s.approx_kl << ',' << s.clip_fraction << ',' << s.grad_norm << ','
    << s.explained_variance << ',' << s.lr << ',' << s.seconds_total << ',' << s.seconds_sim << ','
    << s.seconds_policy << ',' << s.seconds_forward << ',' << s.seconds_backward << ',' << s.seconds_optim
    << ',' << s.rollout_mu_gap << ',' << s.imitation_coef << ',' << s.imitation_loss << ','
    << s.seconds_teacher;
  return o.str();
}

std::string json_row(const ppo::UpdateStats& s) {
  nlohmann::json j = {{"update", s.update},
                      {"env_steps", s.env_steps},
                      {"episodes", s.episodes},
                      {"mean_reward", s.mean_reward},
                      {"success_rate", s.success_rate},
                      {"cf_success_rate", s.cf_success_rate},
                      {"crash_rate", s.crash_rate},
                      {"r_trans", s.r_trans},
                      {"abs_r_col", s.abs_r_col},
                      {"r_free", s.r_free},
                      {"actor_loss", s.actor_loss},
                      {"critic_loss", s.critic_loss},
                      {"pred_loss", s.pred_loss},
                      {"entropy", s.entropy},
                      {"approx_kl", s.approx_kl},
                      {"clip_fraction", s.clip_fraction},
                      {"grad_norm", s.grad_norm},
                      {"explained_variance", s.explained_variance},
                      {"lr", s.lr},
                      {"rollout_mu_gap", s.rollout_mu_gap},
                      {"imitation_coef", s.imitation_coef},
                      {"imitation_loss", s.imitation_loss},
                      {"imitation_labelled", s.imitation_labelled},
                      {"teacher_speed", s.teacher_speed},
                      {"seconds", s.seconds_total}};
  return j.dump();
}

// The config a run was started with: from its checkpoint on --resume.
config::Config resume_config(const TrainOptions& o) {
  const auto ckpt = o.resume + "/checkpoint.safetensors";
  if (!std::filesystem::exists(ckpt)) throw UsageError("--resume: no checkpoint at " + ckpt);
  const auto c = trainer::load_checkpoint(ckpt);
  if (c.meta.config_json.empty()) throw UsageError(ckpt + ": holds no training config");
  config::Config cfg(config::toolkit_schema());
  cfg.merge_yaml(c.meta.config_json, ckpt);  // JSON is YAML; the keys are dotted
  for (const auto& s : o.cfg.overrides) cfg.set(s);
  return cfg;
}

int run_train(const TrainOptions& o) {
  bool printed = false;
  config::Config cfg = o.resume.empty() ? load_config(o.cfg, &printed) : resume_config(o);
  if (printed) return kExitOk;
  if (!o.resume.empty()) cfg.set("run.dir=" + o.resume);
  ppo::TrainDef def = train_def_from_config(cfg);
  // --updates stops early; the learning-rate schedule still spans train.updates, so a run
  // stopped and resumed follows the same schedule as one that never stopped.
  const long stop_at = o.updates > 0 ? std::min(o.updates, def.total_updates) : def.total_updates;
  const std::filesystem::path dir = def.run_dir;
  std::filesystem::create_directories(dir);
  const std::string ckpt = (dir / "checkpoint.safetensors").string();

  std::cerr << "train: building " << def.maps.size() << " maps x " << def.map_base.drones << " drones, model "
            << cfg.get_string("model.preset") << " (" << trainer::to_string(def.model.encoder) << ", "
            << trainer::to_string(def.model.temporal_mode) << ")\n";
  ppo::PpoTrainer trainer(def);
  if (!o.resume.empty()) {
    trainer.load(ckpt);
    std::cerr << "train: resumed " << ckpt << " at update " << trainer.updates_done() << "\n";
  } else {
    std::ofstream(dir / "config.yaml") << cfg.to_yaml();
  }
  if (trainer.updates_done() >= stop_at) {
    std::cerr << "train: already at update " << trainer.updates_done() << " of " << stop_at << "\n";
    return kExitOk;
  }

  // Metrics: a resumed run drops rows past its checkpoint (they will be made again) and appends.
  const auto csv_path = dir / "metrics.csv", jsonl_path = dir / "metrics.jsonl";
  auto keep_rows = [&](const std::filesystem::path& p, bool header) {
    std::vector<std::string> kept;
    std::ifstream in(p);
    std::string line;
    bool first = true;
    while (std::getline(in, line)) {
      if (header && first) {
        first = false;
        continue;
      }
      long u = 0;
      if (header)
        u = std::atol(line.c_str());
      else if (auto k = line.find("\"update\":"); k != std::string::npos)
        u = std::atol(line.c_str() + k + 9);
      if (u <= trainer.updates_done()) kept.push_back(line);
    }
    std::ofstream out(p, std::ios::trunc);
    if (header) out << kCsvHeader << "\n";
    for (const auto& l : kept) out << l << "\n";
  };
  keep_rows(csv_path, true);
  keep_rows(jsonl_path, false);
  std::ofstream csv(csv_path, std::ios::app), jsonl(jsonl_path, std::ios::app);

  const long start = trainer.updates_done();
  const long steps_at_start = trainer.env_steps();
  double elapsed = 0;
  while (trainer.updates_done() < stop_at) {
    ppo::UpdateStats s;
    try {
      s = trainer.run_update();
    } catch (const ppo::NonFiniteError& e) {
      std::cerr << "train: stopped: " << e.what() << "; the last good checkpoint is "
                << (std::filesystem::exists(ckpt) ? ckpt : std::string("(none yet)")) << "\n";
      return kExitFailure;
    }
    elapsed += s.seconds_total;
    csv << csv_row(s) << "\n" << std::flush;
    jsonl << json_row(s) << "\n" << std::flush;
    const long done = s.update - start, left = stop_at - s.update;
    if (!o.quiet) {
      std::fprintf(
          stderr,
          "update %ld/%ld  steps %ld  episodes %d  return %.3f  success %.1f%%  collision-free %.1f%%  "
          "crashed %.1f%%  collisions %.2f  %.0f steps/s  ETA %.0fs\n",
          s.update, stop_at, s.env_steps, s.episodes, s.mean_reward, 100 * s.success_rate,
          100 * s.cf_success_rate, 100 * s.crash_rate, s.abs_r_col,
          static_cast<double>(s.env_steps - steps_at_start) / elapsed,
          elapsed / static_cast<double>(done) * static_cast<double>(left));
    }
    if (s.update % def.checkpoint_every == 0 || s.update == stop_at) trainer.save(ckpt);
  }
  std::cerr << "train: done, checkpoint " << ckpt << "\n";
  if (o.plot) {
    const auto png = (dir / "curves.png").string();
    plot_learning_curves(
        {read_metrics_csv(csv_path.string(), learning_curve_columns(), default_run_label(csv_path.string()))},
        png);
    std::cerr << "train: learning curves " << png << "\n";
  }
  return kExitOk;
}

}  // namespace

void add_train_command(CLI::App& app, Runner& run) {
  auto* cmd =
      app.add_subcommand("train", "train a policy with PPO on the co-training maps (configs/<name>.yaml)");
  auto o = std::make_shared<TrainOptions>();
  add_config_options(cmd, o->cfg);
  cmd->add_option("--resume", o->resume, "continue the run in this directory from its checkpoint");
  cmd->add_option("--updates", o->updates,
                  "stop after this many updates in total (the schedule still spans train.updates)");
  cmd->add_flag("--quiet", o->quiet, "no per-update progress line");
  cmd->add_flag("--plot", o->plot, "after the run, draw its learning curves to <run>/curves.png");
  cmd->callback([&run, o] { run = [o] { return run_train(*o); }; });
}

}  // namespace dtppo::cli
