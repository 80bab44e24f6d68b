// `dtppo train`: PPO co-training (trainer/ppo), or MADDPG / MARDPG with `algo: maddpg` / `mardpg`
// (trainer/ddpg). Progress on stderr, metrics to <run>/metrics.csv and <run>/metrics.jsonl every update, the
// checkpoint to <run>/checkpoint.safetensors every train.checkpoint_every updates (atomic).
// `--resume RUN_DIR` continues from the checkpoint with the config stored in it. A fresh run refuses a
// non-empty run.dir unless --overwrite; one process at a time writes a run directory (RUN_DIR/.lock).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <tuple>
#include <utility>

#include "command.h"
#include "ddpg/ddpg_trainer.h"
#include "dtppo/formats/host/atomic_file.h"
#include "file_guard.h"
#include "learning_curves.h"
#include "model/checkpoint.h"
#include "mpi_job.h"
#include "one_line.h"
#include "ppo/ppo_trainer.h"
#include "train_config.h"

namespace dtppo::cli {
namespace {

struct TrainOptions {
  ConfigOptions cfg;
  std::string resume;  // run directory
  long updates = 0;    // 0: train.updates
  bool quiet = false;
  bool plot = false;       // <run>/curves.png after the run
  bool overwrite = false;  // a fresh run may replace the run files of a non-empty run.dir
};

const char* kCsvHeader =
    "update,env_steps,episodes,mean_reward,success_rate,cf_success_rate,crash_rate,r_trans,abs_r_col,r_free,"
    "actor_loss,critic_loss,"
    "pred_loss,entropy,approx_kl,clip_fraction,grad_norm,explained_variance,lr,seconds,seconds_sim,"
    "seconds_policy,seconds_forward,seconds_backward,seconds_optim,rollout_mu_gap,imitation_coef,imitation_"
    "loss,"
    "seconds_teacher,seconds_comm";

std::string csv_row(const ppo::UpdateStats& s) {
  std::ostringstream o;
  o << std::setprecision(9) << s.update << ',' << s.env_steps << ',' << s.episodes << ',' << s.mean_reward
    << ',' << s.success_rate << ',' << s.cf_success_rate << ',' << s.crash_rate << ',' << s.r_trans << ','
    << s.abs_r_col << ',' << s.r_free << ',' << s.actor_loss << ',' << s.critic_loss << ',' << s.pred_loss
    << ',' << s.entropy << ',' << s.approx_kl << ',' << s.clip_fraction << ',' << s.grad_norm << ','
    << s.explained_variance << ',' << s.lr << ',' << s.seconds_total << ',' << s.seconds_sim << ','
    << s.seconds_policy << ',' << s.seconds_forward << ',' << s.seconds_backward << ',' << s.seconds_optim
    << ',' << s.rollout_mu_gap << ',' << s.imitation_coef << ',' << s.imitation_loss << ','
    << s.seconds_teacher << ',' << s.seconds_comm;
  return o.str();
}

// The trainer of the run's algorithm (`algo`): PPO or MADDPG, behind the calls the loop below makes.
struct AnyTrainer {
  virtual ~AnyTrainer() = default;
  virtual long updates_done() const = 0;
  virtual long env_steps() const = 0;
  // The PPO columns of metrics.csv; `extra`: further metrics.jsonl fields of the algorithm.
  virtual ppo::UpdateStats run_update(nlohmann::json& extra) = 0;
  virtual void save(const std::string& path) = 0;
  virtual void load(const std::string& path) = 0;
};

struct PpoRun final : AnyTrainer {
  ppo::PpoTrainer t;
  PpoRun(const ppo::TrainDef& d, ppo::Collective* peers) : t(d, peers) {}
  long updates_done() const override { return t.updates_done(); }
  long env_steps() const override { return t.env_steps(); }
  ppo::UpdateStats run_update(nlohmann::json&) override { return t.run_update(); }
  void save(const std::string& path) override { t.save(path); }
  void load(const std::string& path) override { t.load(path); }
};

struct DdpgRun final : AnyTrainer {
  ddpg::DdpgTrainer t;
  DdpgRun(const ppo::TrainDef& d, const ddpg::DdpgDef& g) : t(d, g) {}
  long updates_done() const override { return t.updates_done(); }
  long env_steps() const override { return t.env_steps(); }
  ppo::UpdateStats run_update(nlohmann::json& extra) override {
    const ddpg::DdpgStats s = t.run_update();
    extra = {{"q_mean", s.q_mean},
             {"noise", s.noise},
             {"replay_size", s.replay_size},
             {"grad_steps", s.grad_steps},
             {"warmup", s.warmup}};
    return s.base;
  }
  void save(const std::string& path) override { t.save(path); }
  void load(const std::string& path) override { t.load(path); }
};

std::string json_row(const ppo::UpdateStats& s, const nlohmann::json& extra) {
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
                      {"seconds", s.seconds_total},
                      {"seconds_comm", s.seconds_comm}};
  for (const auto& [k, v] : extra.items()) j[k] = v;
  return j.dump();
}

// Keys a resumed run may change: how long it runs, how often it saves and checks the ranks' replicas, and
// how many threads it uses (results are bit-identical to an uninterrupted run only at the same thread
// count). Everything else
// shapes what is learned, so a change would make the run a different experiment under the same name.
const std::set<std::string>& resumable_keys() {
  static const std::set<std::string> kKeys = {"train.updates", "train.checkpoint_every",
                                              "train.replica_check_every", "threads"};
  return kKeys;
}

struct ConfigChange {
  std::string key, before, after, source;
};

// The config a run was started with (from its checkpoint), then -c files and --set overrides; a change
// to a key outside resumable_keys() is refused naming the key.
config::Config resume_config(const TrainOptions& o, std::vector<ConfigChange>& changes) {
  const auto ckpt = o.resume + "/checkpoint.safetensors";
  if (!std::filesystem::exists(ckpt)) throw UsageError("--resume: no checkpoint at " + ckpt);
  const trainer::Checkpoint c = [&] {
    try {
      return trainer::load_checkpoint(ckpt);
    } catch (const std::runtime_error& e) {
      throw UsageError(std::string("--resume: ") + e.what());
    }
  }();
  if (!c.checksummed)
    std::cerr << "train: warning: " << ckpt << " has no checksum (an older checkpoint): not verified\n";
  if (c.meta.config_json.empty()) throw UsageError(ckpt + ": holds no training config");
  config::Config stored(config::toolkit_schema());
  stored.merge_yaml(c.meta.config_json, ckpt);  // JSON is YAML; the keys are dotted
  config::Config cfg = stored;
  for (const auto& f : o.cfg.files) cfg.merge_file(f);
  for (const auto& s : o.cfg.overrides) cfg.set(s);
  const auto a = nlohmann::json::parse(stored.to_json()), b = nlohmann::json::parse(cfg.to_json());
  if (cfg.source_of("run.dir") == "--set" && cfg.get_string("run.dir") != o.resume)
    throw UsageError("--resume: run.dir is the directory resumed (" + o.resume + "), not " +
                     cfg.get_string("run.dir") + "; drop --set run.dir");
  for (const auto& [key, def] : cfg.schema().keys()) {
    if (key == "run.dir") continue;  // always the directory resumed
    const auto& va = a.at(key);
    const auto& vb = b.at(key);
    if (va == vb) continue;
    if (resumable_keys().count(key) == 0)
      throw UsageError(
          "--resume: " + key + " cannot change on resume (the run has " + va.dump() + ", " +
          cfg.source_of(key) + " gives " + vb.dump() +
          "); only train.updates, train.checkpoint_every, train.replica_check_every and threads may; "
          "start a new run for the rest");
    changes.push_back({key, va.dump(), vb.dump(), cfg.source_of(key)});
  }
  cfg.set("run.dir=" + o.resume);
  return cfg;
}

// A fresh run refuses a directory that already holds something, unless --overwrite (which removes the
// run files of run_files() and leaves anything else alone).
void check_fresh_run_dir(const std::string& dir, bool overwrite) {
  const auto entries = run_dir_entries(dir);
  if (entries.empty() || overwrite) return;
  std::string list;
  for (std::size_t i = 0; i < entries.size() && i < 3; ++i) list += (i ? ", " : "") + entries[i];
  if (entries.size() > 3) list += ", ...";
  throw UsageError("run.dir " + dir + " is not empty (" + list + "); continue that run with --resume " + dir +
                   ", replace it with --overwrite, or choose another run.dir");
}

// A field of /proc/meminfo in bytes (0 when unreadable).
double meminfo_bytes(const std::string& field) {
  std::ifstream in("/proc/meminfo");
  std::string key;
  double kb = 0;
  std::string unit;
  while (in >> key >> kb) {
    std::getline(in, unit);
    if (key == field + ":") return kb * 1024.0;
  }
  return 0;
}

std::string gib(double bytes) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(2) << bytes / (1024.0 * 1024.0 * 1024.0) << " GiB";
  return o.str();
}

// The trainer's estimated peak memory against what the machine has free: refused before anything is built.
ppo::MemoryEstimate check_memory(const ppo::TrainDef& def) {
  const ppo::MemoryEstimate m = ppo::estimate_memory(def);
  const double avail = meminfo_bytes("MemAvailable");
  if (avail > 0 && m.total() > avail)
    throw UsageError("train: estimated peak memory " + gib(m.total()) + " (learner batches of " +
                     std::to_string(m.batch_samples) + " samples: " + gib(m.learner_bytes) + "; rollout " +
                     gib(m.rollout_bytes) + ") exceeds the " + gib(avail) +
                     " available; bound it with ppo.minibatch_samples (and ppo.chunk_steps), or lower "
                     "ppo.rollout_steps / sim.episode.max_seconds, sim.drones or sim.map.train");
  return m;
}

void write_text_atomic(const std::filesystem::path& p, const std::string& text) {
  formats::write_file_atomic(p.string(), reinterpret_cast<const std::uint8_t*>(text.data()), text.size());
}

// The error line main() would print for an exception, and its exit code.
std::pair<int, std::string> describe(const std::exception_ptr& p) {
  try {
    std::rethrow_exception(p);
  } catch (const config::ConfigError& e) {
    return {kExitUsage, "dtppo: config error: " + one_line(e.what())};
  } catch (const UsageError& e) {
    return {kExitUsage, "dtppo: error: " + one_line(e.what())};
  } catch (const std::invalid_argument& e) {
    return {kExitUsage, "dtppo: error: " + one_line(e.what())};
  } catch (const std::exception& e) {
    return {kExitFailure, "dtppo: failed: " + one_line(e.what())};
  }
}

// A step every rank of a job takes before training starts: when it fails on any rank, the lowest rank
// that failed prints its one line, every rank ends with the worst exit code, and nothing more is done (no
// rank is left blocked, nothing is written). A job of one runs it plainly (exceptions reach main()).
template <class Step>
void on_every_rank(MpiJob& job, Step&& step) {
  if (!job.distributed()) {
    step();
    return;
  }
  int code = 0;
  std::string line;
  try {
    step();
  } catch (...) {
    std::tie(code, line) = describe(std::current_exception());
  }
  const MpiJob::Verdict v = job.agree(code);
  if (v.code == 0) return;
  if (job.rank() == v.rank) std::cerr << line << "\n";
  throw AgreedFailure{v.code};
}

// Every rank must train the same config with the same binary: each hashes its resolved config and its
// executable; a rank that differs from rank 0 is refused by name.
void check_same_run(MpiJob& job, const std::string& config_text) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : config_text) {
    h ^= c;
    h *= 1099511628211ull;
  }
  const auto configs = job.gather(h), binaries = job.gather(executable_hash());
  on_every_rank(job, [&] {
    std::string cfg_ranks, bin_ranks;
    for (std::size_t r = 1; r < configs.size(); ++r) {
      if (configs[r] != configs[0]) cfg_ranks += (cfg_ranks.empty() ? "" : ", ") + std::to_string(r);
      if (binaries[r] != binaries[0]) bin_ranks += (bin_ranks.empty() ? "" : ", ") + std::to_string(r);
    }
    if (!cfg_ranks.empty())
      throw UsageError("rank(s) " + cfg_ranks +
                       " resolved a different config than rank 0: every rank of an " +
                       "MPI job must get the same --config, --set and config files");
    if (!bin_ranks.empty())
      throw UsageError("rank(s) " + bin_ranks +
                       " run a different dtppo executable than rank 0: every rank "
                       "of an MPI job must run the same build");
  });
}

int train(const TrainOptions& o, MpiJob& job) {
  const bool lead = job.lead();  // rank 0 alone writes the run's files and prints progress
  bool printed = false;
  std::vector<ConfigChange> changes;
  config::Config cfg(config::toolkit_schema());
  ppo::TrainDef def;
  long stop_at = 0;
  ppo::MemoryEstimate mem;
  std::unique_ptr<AnyTrainer> trainer_ptr;
  std::string algo = "ppo";
  // Before anything is written: the config, the maps and the model, the checkpoint resumed (every rank
  // reads it). A definition they refuse (exit 2) leaves nothing behind.
  on_every_rank(job, [&] {
    if (o.updates < 0)
      throw UsageError("--updates must be >= 0 (0: train.updates), got " + std::to_string(o.updates));
    if (!o.resume.empty() && o.overwrite)
      throw UsageError("--overwrite: not with --resume (it would remove the run resumed)");
    if (job.distributed() && o.cfg.print) throw UsageError("--print-config: run it without mpiexec");
    cfg = o.resume.empty() ? load_config(o.cfg, &printed) : resume_config(o, changes);
    if (printed) return;
    if (!o.resume.empty() && o.cfg.print) return;
    def = train_def_from_config(cfg);
    algo = train_algo(cfg);
    if (algo != "ppo" && job.distributed())
      throw UsageError("algo " + algo + " trains in one process: run it without mpiexec");
    // --updates stops early; the learning-rate schedule still spans train.updates, so a run
    // stopped and resumed follows the same schedule as one that never stopped.
    stop_at = o.updates > 0 ? std::min(o.updates, def.total_updates) : def.total_updates;
    if (lead && o.resume.empty()) check_fresh_run_dir(def.run_dir, o.overwrite);
    // Each rank holds its shard's rollout; the learner's batches are the run's (an upper bound per rank).
    if (algo == "maddpg" || algo == "mardpg") {
      const ddpg::DdpgDef g = ddpg_def_from_config(cfg);
      mem.rollout_bytes = ddpg::DdpgTrainer::replay_bytes(def, g);
      const double avail = meminfo_bytes("MemAvailable");
      if (avail > 0 &&
          2 * mem.rollout_bytes > avail)  // the buffer, and its copy while the companion is written
        throw UsageError("train: the replay buffer needs " + gib(mem.rollout_bytes) +
                         " (twice that while it is "
                         "saved), more than the " +
                         gib(avail) + " available; lower maddpg.buffer_size");
      trainer_ptr = std::make_unique<DdpgRun>(def, g);
    } else {
      mem = check_memory(def);
      trainer_ptr = std::make_unique<PpoRun>(def, job.peers());
    }
    if (!o.resume.empty()) {
      const std::string ckpt = (std::filesystem::path(def.run_dir) / "checkpoint.safetensors").string();
      try {
        trainer_ptr->load(ckpt);
      } catch (const std::runtime_error& e) {
        throw UsageError(std::string("--resume: ") + e.what());
      }
    }
  });
  if (printed) return kExitOk;
  if (!o.resume.empty() && o.cfg.print) {  // the config the resumed run would use
    std::cout << cfg.to_yaml();
    return kExitOk;
  }
  if (job.distributed()) check_same_run(job, def.config_text);
  AnyTrainer& trainer = *trainer_ptr;
  const std::filesystem::path dir = def.run_dir;
  const std::string ckpt = (dir / "checkpoint.safetensors").string();
  std::unique_ptr<RunLock> lock;  // one writer per run directory
  on_every_rank(job, [&] {
    if (!lead) return;
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec || !std::filesystem::is_directory(dir))
      throw UsageError("run.dir " + dir.string() + ": cannot create the directory" +
                       (ec ? ": " + ec.message() : ""));
    lock = std::make_unique<RunLock>(dir.string());
    if (o.resume.empty()) {
      check_fresh_run_dir(dir.string(), o.overwrite);  // again, under the lock
      if (o.overwrite)
        for (const auto& f : run_files()) std::filesystem::remove_all(dir / f);  // replay/ is a directory
    }
  });
  if (lead) {
    std::cerr << "train: " << algo << ", " << def.maps.size() << " maps x " << def.map_base.drones
              << " drones, model " << cfg.get_string("model.preset") << " ("
              << trainer::to_string(def.model.encoder) << ", " << trainer::to_string(def.model.temporal_mode)
              << ")";
    if (algo == "ppo")
      std::cerr << ", estimated peak memory " << gib(mem.total()) << " (learner batches of "
                << mem.batch_samples << " samples)";
    else
      std::cerr << ", replay buffer " << gib(mem.rollout_bytes);
    std::cerr << "\n";
    if (job.distributed())
      std::cerr << "train: " << job.size() << " ranks, each with its maps' envs and " << def.threads
                << " thread(s); rank 0 writes " << dir.string() << "\n";
  }

  if (!o.resume.empty()) {
    if (lead) std::cerr << "train: resumed " << ckpt << " at update " << trainer.updates_done() << "\n";
    // What changed goes on record: the run's config.yaml shows the config in force, resume.log says when.
    std::string line = "update " + std::to_string(trainer.updates_done()) + ": resumed";
    if (job.distributed()) line += " on " + std::to_string(job.size()) + " ranks";
    if (changes.empty()) line += ", config unchanged";
    for (const auto& ch : changes) {
      line += "; " + ch.key + " " + ch.before + " -> " + ch.after + " (" + ch.source + ")";
      if (lead)
        std::cerr << "train: resume changes " << ch.key << " from " << ch.before << " to " << ch.after
                  << "\n";
    }
    if (!changes.empty()) {  // the checkpoint and config.yaml carry the config in force from now on
      trainer.save(ckpt);    // every rank: it gathers the env counters
      if (lead) write_text_atomic(dir / "config.yaml", cfg.to_yaml());
    }
    if (lead) std::ofstream(dir / "resume.log", std::ios::app) << line << "\n";
  } else if (lead) {
    write_text_atomic(dir / "config.yaml", cfg.to_yaml());
  }
  if (trainer.updates_done() >= stop_at) {
    if (lead) std::cerr << "train: already at update " << trainer.updates_done() << " of " << stop_at << "\n";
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
  std::ofstream csv, jsonl;
  if (lead) {
    keep_rows(csv_path, true);
    keep_rows(jsonl_path, false);
    csv.open(csv_path, std::ios::app);
    jsonl.open(jsonl_path, std::ios::app);
  }

  const long start = trainer.updates_done();
  const long steps_at_start = trainer.env_steps();
  double elapsed = 0;
  while (trainer.updates_done() < stop_at) {
    ppo::UpdateStats s;
    nlohmann::json extra = nlohmann::json::object();
    try {
      s = trainer.run_update(extra);
    } catch (const ppo::NonFiniteError& e) {
      std::cerr << "train: stopped: " << e.what() << "; the last good checkpoint is "
                << (std::filesystem::exists(ckpt) ? ckpt : std::string("(none yet)")) << "\n";
      return kExitFailure;  // in a job, this rank alone may see it: run_train ends the job
    } catch (const ppo::ReplicaMismatchError& e) {  // every rank throws it: a clean stop
      if (lead)
        std::cerr << "train: stopped: " << e.what() << "; the last good checkpoint is "
                  << (std::filesystem::exists(ckpt) ? ckpt : std::string("(none yet)")) << "\n";
      throw AgreedFailure{kExitFailure};
    }
    elapsed += s.seconds_total;
    if (lead) {
      csv << csv_row(s) << "\n" << std::flush;
      jsonl << json_row(s, extra) << "\n" << std::flush;
    }
    const long done = s.update - start, left = stop_at - s.update;
    if (!o.quiet && lead) {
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
  if (lead) std::cerr << "train: done, checkpoint " << ckpt << "\n";
  if (o.plot && lead) {
    const auto png = (dir / "curves.png").string();
    plot_learning_curves(
        {read_metrics_csv(csv_path.string(), learning_curve_columns(), default_run_label(csv_path.string()))},
        png);
    std::cerr << "train: learning curves " << png << "\n";
  }
  return kExitOk;
}

int run_train(const TrainOptions& o) {
  std::unique_ptr<MpiJob> job;
  try {
    job = std::make_unique<MpiJob>();
  } catch (const UsageError& e) {  // launched by mpiexec, built without MPI: rank 0 says so, all exit 2
    if (launch_from_environment().rank == 0) std::cerr << "dtppo: error: " << one_line(e.what()) << "\n";
    return kExitUsage;
  }
  if (!job->distributed()) return train(o, *job);
  try {
    const int code = train(o, *job);
    if (code != kExitOk) job->abort(code);  // this rank alone failed (a non-finite loss on its shard)
    return code;
  } catch (const AgreedFailure& f) {
    return f.code;
  } catch (...) {
    // Past the agreed start a rank that fails alone ends the job: its peers would wait for it forever.
    const auto [code, line] = describe(std::current_exception());
    std::cerr << "rank " << job->rank() << ": " << line << "\n";
    job->abort(code);
    return code;
  }
}

}  // namespace

void add_train_command(CLI::App& app, Runner& run) {
  auto* cmd = app.add_subcommand(
      "train",
      "train a policy on the co-training maps (configs/<name>.yaml): PPO, or MADDPG / MARDPG with algo: "
      "maddpg / mardpg");
  auto o = std::make_shared<TrainOptions>();
  add_config_options(cmd, o->cfg);
  cmd->add_option("--resume", o->resume,
                  "continue the run in this directory from its checkpoint (with -c/--set only train.updates, "
                  "train.checkpoint_every, train.replica_check_every and threads may change; under "
                  "mpiexec any rank count)");
  cmd->add_option("--updates", o->updates,
                  "stop after this many updates in total (the schedule still spans train.updates)");
  cmd->add_flag("--quiet", o->quiet, "no per-update progress line");
  cmd->add_flag("--overwrite", o->overwrite,
                "start afresh in a run.dir that already holds a run: removes its checkpoint.safetensors, "
                "config.yaml, metrics.csv, metrics.jsonl, resume.log and curves.png (other files stay)");
  cmd->add_flag("--plot", o->plot, "after the run, draw its learning curves to <run>/curves.png");
  cmd->callback([&run, o] { run = [o] { return run_train(*o); }; });
}

}  // namespace dtppo::cli
