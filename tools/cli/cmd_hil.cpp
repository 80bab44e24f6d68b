// `dtppo hil`: fly policies in firmware instances over the link (host or qemu).
//
// The sim owns the world; every drone's policy runs in its own firmware
// process (fw_host, or a Cortex-M image under qemu-system-arm), reached only
// through the link protocol (firmware_port/PROTOCOL.md). Faults are injected
// on the way to the firmware; with --compare every setpoint is checked against
// the runtime stepped in process on the same inputs.
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <iterator>
#include <memory>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "blob_file_policy.h"
#include "command.h"
#include "dtppo/formats/primitives.h"
#include "dtppo/fw/policy.h"
#include "dtppo/fw/protocol.h"
#include "dtppo/fw/runtime_policy.h"
#include "firmware_process.h"
#include "policy/blob_export.h"
#include "policy_contract.h"
#include "sim/env_step.h"
#include "sim/map_generator.h"
#include "sim/map_presets.h"
#include "sim/observation_layout.h"
#include "sim_config.h"

namespace dtppo::cli {
namespace {

struct HilOptions {
  std::string blob;
  std::string fw = "host";
  std::string elf;
  std::string fw_host;
  std::string map;
  int drones = -1;
  int episodes = 1;
  int max_steps = 0;
  double drop = 0;
  double corrupt = 0;
  int delay_steps = 0;
  std::string kill;  // K@T
  long long seed = -1;
  bool compare = false;
  double tol = -1;
  double timeout_s = 10;
};

std::string self_dir() {
  char buf[4096];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0) return ".";
  std::string p(buf, static_cast<size_t>(n));
  const auto slash = p.find_last_of('/');
  return slash == std::string::npos ? "." : p.substr(0, slash);
}

std::vector<std::string> firmware_command(const HilOptions& o) {
  const std::vector<std::string> qemu = {"-nographic",
                                         "-monitor",
                                         "none",
                                         "-serial",
                                         "stdio",
                                         "-semihosting-config",
                                         "enable=on,target=native",
                                         "-icount",
                                         "shift=0",
                                         "-kernel",
                                         o.elf};
  if (o.fw == "host") {
    if (o.blob.empty()) throw UsageError("hil: --fw host needs --blob");
    const std::string exe = o.fw_host.empty() ? self_dir() + "/fw_host" : o.fw_host;
    return {exe, "--blob", o.blob};
  }
  if (o.fw == "qemu-m7" || o.fw == "qemu-m4") {
    if (o.elf.empty()) throw UsageError("hil: --fw " + o.fw + " needs --elf (an image built with the model)");
    std::vector<std::string> c = {"qemu-system-arm", "-M"};
    if (o.fw == "qemu-m7") {
      c.insert(c.end(), {"mps2-an500", "-cpu", "cortex-m7"});
    } else {
      c.push_back("netduinoplus2");
    }
    c.insert(c.end(), qemu.begin(), qemu.end());
    return c;
  }
  throw UsageError("hil: --fw must be host, qemu-m7 or qemu-m4, got '" + o.fw + "'");
}

// An in-process runtime on the blob (for --compare).
struct LocalPolicy {
  fw::BlobFilePolicy blob;
  fw::Policy policy;
  explicit LocalPolicy(const std::string& path) {
    const int rc = blob.open(path);
    if (rc == fw::BlobFilePolicy::kUnreadable) throw UsageError("hil: cannot read --blob '" + path + "'");
    if (rc != 0) throw UsageError("hil: --blob '" + path + "': " + dtppo_rt_strerror(rc));
    policy = blob.rt.policy();
  }
};

struct DroneLink {
  std::unique_ptr<fw::FirmwareProcess> fw;
  std::unique_ptr<LocalPolicy> local;
  std::deque<std::array<float, 4>> pending;  // --delay-steps
  float last[4] = {0, 0, 0, 0};
  bool killed = false;
  // Fault bookkeeping.
  uint32_t frames_sent = 0, dropped = 0, corrupted = 0;
  uint32_t ok = 0, holds = 0, safe = 0, errors = 0, no_answer = 0;
  uint32_t acted_on_bad = 0;     // setpoints for ticks whose sensor frame never arrived intact
  std::set<uint32_t> bad_ticks;  // ticks whose sensor frame was dropped or damaged
};

// One drone's frames of one tick, from the sim's features (dtppo/formats/policy_input.h).
void frames_of(const sim::WorldModel& m, const sim::EnvData& d, int i, uint32_t tick, bool start,
               fw::Message& sensor, fw::Message nb[fw::kMaxNeighbors], fw::DecisionInput& in) {
  const int od = m.obs_dim();
  const size_t base = static_cast<size_t>(i) * static_cast<size_t>(m.feature_dim());
  const double* f = d.features.data() + base;
  const int sd = sim::slot_dim(m.rays());
  in = fw::DecisionInput{};
  in.tick = tick;
  in.episode_start = start;
  for (int s = 0; s < 1 + fw::kMaxNeighbors; ++s) {
    const double* q = f + s * sd;
    fw::AgentInput& a = in.agents[s];
    a.exists = formats::slot_exists(q) ? 1 : 0;
    if (a.exists) formats::unpack_slot(q, od, a.obs, a);
  }
  sensor.header.type = fw::MsgType::kSensor;
  sensor.sensor = fw::SensorFrame{};
  sensor.sensor.tick = tick;
  sensor.sensor.n_neighbors = fw::kMaxNeighbors;
  sensor.sensor.flags = start ? fw::kSensorEpisodeStart : 0;
  std::memcpy(sensor.sensor.obs, in.agents[0].obs, sizeof sensor.sensor.obs);
  std::memcpy(sensor.sensor.prev_action, in.agents[0].prev_action, sizeof sensor.sensor.prev_action);
  sensor.sensor.last_reward = in.agents[0].prev_reward;
  for (int k = 0; k < fw::kMaxNeighbors; ++k) {
    const fw::AgentInput& a = in.agents[1 + k];
    fw::Message& n = nb[k];
    n.header.type = fw::MsgType::kNeighbor;
    n.neighbor = fw::NeighborFrame{};
    n.neighbor.tick = tick;
    n.neighbor.slot = static_cast<uint8_t>(k);
    n.neighbor.flags = sensor.sensor.flags;
    n.neighbor.exists = a.exists;
    if (!a.exists) continue;
    std::memcpy(n.neighbor.obs, a.obs, sizeof n.neighbor.obs);
    std::memcpy(n.neighbor.rel_pos, a.rel_pos, sizeof n.neighbor.rel_pos);
    std::memcpy(n.neighbor.rel_vel, a.rel_vel, sizeof n.neighbor.rel_vel);
    std::memcpy(n.neighbor.prev_action, a.prev_action, sizeof n.neighbor.prev_action);
    n.neighbor.prev_reward = a.prev_reward;
  }
}

// Whether `exe` names an executable file (a bare name is looked up on PATH).
bool executable_exists(const std::string& exe) {
  if (exe.find('/') != std::string::npos) return ::access(exe.c_str(), X_OK) == 0;
  const char* path = std::getenv("PATH");
  std::string dirs = path != nullptr ? path : "";
  for (std::size_t b = 0; b <= dirs.size();) {
    const std::size_t e = std::min(dirs.find(':', b), dirs.size());
    const std::string dir = e > b ? dirs.substr(b, e - b) : ".";
    if (::access((dir + "/" + exe).c_str(), X_OK) == 0) return true;
    b = e + 1;
  }
  return false;
}

int run_hil(const HilOptions& o, const config::Config& cfg) {
  if (!(o.drop >= 0 && o.drop <= 1))
    throw UsageError("hil: --drop is a probability in [0, 1], got " + std::to_string(o.drop));
  if (!(o.corrupt >= 0 && o.corrupt <= 1))
    throw UsageError("hil: --corrupt is a probability in [0, 1], got " + std::to_string(o.corrupt));
  if (o.delay_steps < 0) throw UsageError("hil: --delay-steps must be >= 0");
  if (o.episodes <= 0)
    throw UsageError("hil: --episodes must be positive, got " + std::to_string(o.episodes));
  if (o.max_steps < 0) throw UsageError("hil: --max-steps must be >= 0 (0: until done)");
  if (!(o.timeout_s > 0 && o.timeout_s <= 3600))
    throw UsageError("hil: --timeout-s must be in (0, 3600] seconds, got " + std::to_string(o.timeout_s));
  if (!(std::isfinite(o.tol) && o.tol <= 1))
    throw UsageError("hil: --tol must be a finite tolerance <= 1 (or < 0: the default)");
  if (o.drones == 0 || o.drones < -1 || o.drones > 1024)
    throw UsageError("hil: --drones must be in [1, 1024], got " + std::to_string(o.drones));
  int kill_k = -1, kill_t = -1;
  char tail = 0;
  if (!o.kill.empty() &&
      (std::sscanf(o.kill.c_str(), "%d@%d%c", &kill_k, &kill_t, &tail) != 2 || kill_k < 0 || kill_t < 0))
    throw UsageError("hil: --kill-drone must be K@T (drone index >= 0 @ decision step >= 0), got '" + o.kill +
                     "'");
  const bool faults = o.drop > 0 || o.corrupt > 0 || o.delay_steps > 0 || kill_k >= 0;
  if (o.compare && o.blob.empty()) throw UsageError("hil: --compare needs --blob");

  sim::SimDef def = sim_def_from_config(cfg);
  const std::string map_name = o.map.empty() ? sim::test_map_names().front() : o.map;
  sim::MapDef md = map_from_config(cfg, map_name);
  if (o.drones > 0) md.drones = o.drones;
  if (kill_k >= md.drones)
    throw UsageError("hil: --kill-drone " + o.kill + ": drone " + std::to_string(kill_k) +
                     " does not exist (the map has " + std::to_string(md.drones) + " drones)");
  bool firmware_shield = false;
  if (!o.blob.empty()) {
    // The firmware sends the raw action; the sim turns it into a velocity, so it must do so the way the
    // policy was trained, at the rate it was trained for, with the observation it was trained on
    // (the policy's contract, policy_contract.h).
    std::ifstream in(o.blob, std::ios::binary);
    if (!in) throw UsageError("hil: cannot read --blob '" + o.blob + "'");
    const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                          std::istreambuf_iterator<char>());
    const formats::BlobBundle bundle = check_blob_contract(bytes, def, "hil: --blob " + o.blob);
    // The firmware flies the blob's own range shield (firmware_port/src/runtime_policy.cpp), as the
    // drone would: the sim's flight stack must not filter its setpoints a second time.
    firmware_shield = bundle.shield == DTPPO_SHIELD_RANGE;
    if (firmware_shield) def.shield.enabled = false;
  }
  const sim::WorldModel model(def, sim::generate_map(md));
  if (model.obs_dim() != fw::kObsDim)
    throw UsageError("hil: the link carries layout-1 observations of " + std::to_string(fw::kObsDim) +
                     " floats; this sim config has " + std::to_string(model.obs_dim()));
  sim::EnvData d = sim::make_env_data(model);
  const int n = model.drones();
  const auto seed = static_cast<std::uint64_t>(o.seed >= 0 ? o.seed : cfg.get_int("seed"));
  std::mt19937_64 rng(seed ^ 0x48494cull);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  // The policy is the same for every drone (the tolerance for --compare: bit for bit on the host).
  const double tol = o.tol >= 0 ? o.tol : (o.fw == "host" ? 0.0 : 1e-5);

  const auto cmd = firmware_command(o);
  if (!executable_exists(cmd.front()))
    throw UsageError("hil: the firmware executable " + cmd.front() + " is missing or not executable" +
                     (o.fw == "host" ? std::string(" (build fw_host, or give --fw-host)")
                                     : std::string(" (install qemu-system-arm)")));
  if (o.fw != "host" && ::access(o.elf.c_str(), R_OK) != 0)
    throw UsageError("hil: --elf " + o.elf + " is missing");
  std::cerr << "dtppo hil: map " << map_name << ", " << n << " drones, firmware " << o.fw << " x " << n
            << (faults ? ", faults on" : "") << "\n";
  std::cerr << "dtppo hil: shield: "
            << (firmware_shield      ? "the firmware's (the blob asks for the range shield)"
                : def.shield.enabled ? "the sim's flight stack (sim.shield.enabled)"
                                     : "none")
            << "\n";
  std::vector<DroneLink> links(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    auto& l = links[static_cast<size_t>(i)];
    l.fw = std::make_unique<fw::FirmwareProcess>(cmd, static_cast<uint16_t>(0x4800 + i));
    if (o.compare) l.local = std::make_unique<LocalPolicy>(o.blob);
  }
  for (int i = 0; i < n; ++i)
    if (!links[static_cast<size_t>(i)].fw->wait_heartbeat(60))
      throw std::runtime_error("hil: the firmware of drone " + std::to_string(i) + " (" + cmd.front() +
                               ") sent no heartbeat within 60 s (it did not boot)");
  std::cerr << "dtppo hil: " << n << " firmware instances up\n";

  auto damage = [&](std::vector<uint8_t>& w, DroneLink& l) -> bool {
    ++l.frames_sent;
    if (u01(rng) < o.drop) {
      ++l.dropped;
      w.clear();
      return true;
    }
    if (u01(rng) < o.corrupt && w.size() > 1) {
      const size_t at = static_cast<size_t>(u01(rng) * static_cast<double>(w.size() - 1));
      const uint8_t mask = static_cast<uint8_t>(1u << static_cast<unsigned>(u01(rng) * 8));
      uint8_t b = static_cast<uint8_t>(w[at] ^ mask);
      if (b == 0) b = static_cast<uint8_t>(w[at] ^ (mask == 1 ? 2 : 1));  // never a new delimiter
      w[at] = b;
      ++l.corrupted;
      return true;
    }
    return false;
  };

  double max_diff = 0;
  uint64_t compared = 0, mismatches = 0;
  std::vector<double> actions(static_cast<size_t>(4 * n), 0.0);
  std::cout << "episode  steps  sim_s    r_trans    |r_col|    r_free     reward  success\n";
  for (int ep = 0; ep < o.episodes; ++ep) {
    sim::env_reset(model, d, seed * 1000003ull + static_cast<std::uint64_t>(ep));
    for (auto& l : links) {
      l.pending.clear();
      std::memset(l.last, 0, sizeof l.last);
      if (l.local) l.local->policy.reset(l.local->policy.ctx);
    }
    uint32_t tick = 0;
    while (!d.done && (o.max_steps <= 0 || static_cast<int>(tick) < o.max_steps)) {
      std::vector<int> sent_ok(static_cast<size_t>(n), 0);  // 1: every frame of the tick went out intact
      std::vector<fw::DecisionInput> inputs(static_cast<size_t>(n));
      for (int i = 0; i < n; ++i) {
        auto& l = links[static_cast<size_t>(i)];
        if (i == kill_k && static_cast<int>(tick) == kill_t && !l.killed) {
          l.fw->kill_now();
          l.killed = true;
          std::cerr << "dtppo hil: killed the firmware of drone " << i << " at step " << tick << "\n";
        }
        if (l.killed || !d.drones[static_cast<size_t>(i)].active) continue;
        fw::Message sensor, nb[fw::kMaxNeighbors];
        frames_of(model, d, i, tick, tick == 0, sensor, nb, inputs[static_cast<size_t>(i)]);
        bool intact = true, sensor_intact = true;
        for (auto& m : nb) {
          auto w = l.fw->encode(m);
          if (damage(w, l)) intact = false;
          if (!w.empty()) l.fw->write(w);
        }
        auto w = l.fw->encode(sensor);
        if (damage(w, l)) intact = sensor_intact = false;
        if (!w.empty()) l.fw->write(w);
        sent_ok[static_cast<size_t>(i)] = sensor_intact ? (intact ? 1 : 2) : 0;
      }
      for (int i = 0; i < n; ++i) {
        auto& l = links[static_cast<size_t>(i)];
        std::array<float, 4> act{0, 0, 0, 0};
        const int state = sent_ok[static_cast<size_t>(i)];
        if (l.killed || !d.drones[static_cast<size_t>(i)].active) {
          // A dead firmware commands nothing: the drone gets the safe action (zero velocity).
        } else if (state == 0) {
          // The sensor frame never arrived intact: no setpoint may come for this tick; hold the last one.
          std::memcpy(act.data(), l.last, sizeof l.last);
          l.bad_ticks.insert(tick);
          ++l.no_answer;
        } else {
          fw::Message m;
          bool got = false;
          while (l.fw->recv(m, o.timeout_s)) {
            if (m.header.type != fw::MsgType::kSetpoint) continue;
            if (m.setpoint.status == fw::SetpointStatus::kSafeTimeout) continue;
            if (m.setpoint.tick != tick) {
              // A late answer to a tick we gave up on is fine; an answer to a damaged tick is not.
              if (l.bad_ticks.count(m.setpoint.tick)) ++l.acted_on_bad;
              continue;
            }
            got = true;
            break;
          }
          if (!got) {
            ++l.no_answer;
          } else {
            const auto& sp = m.setpoint;
            if (sp.status == fw::SetpointStatus::kOk) {
              ++l.ok;
              if (state == 2) ++l.acted_on_bad;  // decided although a neighbour frame was damaged
            } else if (sp.status == fw::SetpointStatus::kHold) {
              ++l.holds;
            } else {
              ++l.errors;
            }
            std::memcpy(act.data(), sp.action, sizeof sp.action);
            std::memcpy(l.last, sp.action, sizeof l.last);
            if (l.local && sp.status == fw::SetpointStatus::kOk && state == 1 && !faults) {
              float want[4];
              auto& p = l.local->policy;
              if (p.step(p.ctx, inputs[static_cast<size_t>(i)], want) == 0) {
                ++compared;
                bool same = true;
                for (int k = 0; k < 4; ++k) {
                  const double df =
                      std::fabs(static_cast<double>(want[k]) - static_cast<double>(sp.action[k]));
                  if (df > max_diff) max_diff = df;
                  if (tol == 0 ? std::memcmp(&want[k], &sp.action[k], 4) != 0 : !(df <= tol)) same = false;
                }
                if (!same) ++mismatches;
              }
            }
          }
        }
        l.pending.push_back(act);
        const auto& use = l.pending.size() > static_cast<size_t>(o.delay_steps)
                              ? l.pending.front()
                              : std::array<float, 4>{0, 0, 0, 0};
        for (int k = 0; k < 4; ++k) actions[4 * static_cast<size_t>(i) + static_cast<size_t>(k)] = use[k];
        if (l.pending.size() > static_cast<size_t>(o.delay_steps)) l.pending.pop_front();
      }
      sim::env_step(model, d, actions.data());
      ++tick;
      if (tick % 48 == 0) std::cerr << "dtppo hil: episode " << ep + 1 << ", " << tick / 48 << " s flown\n";
    }
    const auto& e = d.metrics;
    std::cout << std::setw(7) << ep + 1 << std::setw(7) << tick << std::fixed << std::setprecision(2)
              << std::setw(7) << tick / static_cast<double>(def.flight.rates.decision_hz)
              << std::setprecision(3) << std::setw(11) << e.mean_r_trans << std::setw(11) << e.mean_abs_r_col
              << std::setw(10) << e.mean_r_free << std::setw(11) << e.mean_reward << std::setw(9)
              << e.success_rate << (d.done ? "" : "  (stopped at --max-steps)") << "\n";
  }

  // Counters from every firmware; every damaged frame must have been rejected and counted.
  bool ok = true;
  std::vector<std::string> failed;  // which checks failed, for the verdict line
  auto fail_check = [&](const std::string& why) {
    ok = false;
    failed.push_back(why);
  };
  std::cout << "drone  sent  dropped  corrupted  fw_rejected  fw_lost  ok  holds  errors  no_answer  "
               "acted_on_bad\n";
  for (int i = 0; i < n; ++i) {
    auto& l = links[static_cast<size_t>(i)];
    fw::StatusFrame st{};
    const bool have = !l.killed && l.fw->shutdown(st, o.timeout_s);
    const int code = l.killed ? -1 : l.fw->wait_exit(o.timeout_s);
    const uint32_t rej = have ? st.link.rejected_total() : 0;
    std::cout << std::setw(5) << i << std::setw(6) << l.frames_sent << std::setw(9) << l.dropped
              << std::setw(11) << l.corrupted << std::setw(13) << (have ? std::to_string(rej) : "-")
              << std::setw(9) << (have ? std::to_string(st.link.lost) : "-") << std::setw(4) << l.ok
              << std::setw(7) << l.holds << std::setw(8) << l.errors << std::setw(11) << l.no_answer
              << std::setw(14) << l.acted_on_bad << (l.killed ? "  (killed)" : "") << "\n";
    if (l.acted_on_bad != 0)
      fail_check("drone " + std::to_string(i) + " acted on " + std::to_string(l.acted_on_bad) +
                 " damaged inputs");
    if (!l.killed) {
      // Stale rejections can add to the count (a damaged sensor frame leaves its neighbours unused but
      // valid).
      const uint32_t link_level = have ? rej - st.link.rejected[static_cast<int>(fw::Reject::kStale)] -
                                             st.link.rejected[static_cast<int>(fw::Reject::kDuplicate)]
                                       : 0;
      if (!have)
        fail_check("drone " + std::to_string(i) + " sent no status at shutdown");
      else if (link_level != l.corrupted)
        fail_check("drone " + std::to_string(i) + " rejected " + std::to_string(link_level) + " frames, " +
                   std::to_string(l.corrupted) + " were corrupted");
      if (code != 0) fail_check("drone " + std::to_string(i) + " firmware exit code " + std::to_string(code));
    }
  }
  if (o.compare) {
    std::cout << "compare: " << compared << " setpoints checked against the in-process runtime, "
              << mismatches << " differ (tolerance " << tol << "), max |diff| " << std::scientific
              << std::setprecision(3) << max_diff << "\n";
    if (mismatches != 0)
      fail_check(std::to_string(mismatches) + " setpoints differ from the in-process runtime");
    if (compared == 0) fail_check("--compare checked no setpoint");
  }
  if (ok) {
    std::cout << "hil: OK\n";
  } else {
    std::string why;
    for (std::size_t k = 0; k < failed.size() && k < 4; ++k) why += (k ? "; " : "") + failed[k];
    if (failed.size() > 4) why += "; and " + std::to_string(failed.size() - 4) + " more";
    std::cout << "hil: FAILED: " << why << "\n";
  }
  return ok ? kExitOk : kExitFailure;
}

}  // namespace

void add_hil_command(CLI::App& app, Runner& run) {
  auto* cmd = app.add_subcommand("hil", "fly policies in firmware instances over the link (host or qemu)");
  auto opts = std::make_shared<ConfigOptions>();  // outlives parsing: the runner reads it
  auto h = std::make_shared<HilOptions>();
  add_config_options(cmd, *opts);
  cmd->add_option("--blob", h->blob,
                  "runtime blob (dtppo convert): fw_host loads it; --compare steps it in process");
  cmd->add_option("--fw", h->fw, "firmware: host, qemu-m7 or qemu-m4");
  cmd->add_option("--elf", h->elf, "Cortex-M image with the model linked in (--fw qemu-*)");
  cmd->add_option("--fw-host", h->fw_host, "fw_host executable (default: next to dtppo)");
  cmd->add_option("--map", h->map, "map preset (default: the first unseen test map)");
  cmd->add_option("--drones", h->drones, "drones (default: the map's)");
  cmd->add_option("--episodes", h->episodes, "episodes");
  cmd->add_option("--max-steps", h->max_steps, "stop an episode after this many decisions (0: until done)");
  cmd->add_option("--drop", h->drop, "probability of dropping each frame to the firmware");
  cmd->add_option("--corrupt", h->corrupt, "probability of flipping one bit of each frame to the firmware");
  cmd->add_option("--delay-steps", h->delay_steps, "apply each setpoint this many decisions late");
  cmd->add_option("--kill-drone", h->kill, "K@T: kill drone K's firmware at decision step T");
  cmd->add_option("--seed", h->seed, "episode seed (default: the config's)")
      ->check(CLI::Range(0LL, 1000000000000000000LL));
  cmd->add_flag("--compare", h->compare, "check every setpoint against the runtime in process (no faults)");
  cmd->add_option("--tol", h->tol, "--compare tolerance (default 0 = bit for bit on host, 1e-5 on qemu)");
  cmd->add_option("--timeout-s", h->timeout_s, "wall-clock wait for one setpoint");
  cmd->callback([&run, opts, h] {
    run = [opts, h] {
      bool printed = false;
      const config::Config cfg = load_config(*opts, &printed);
      if (printed) return kExitOk;
      return run_hil(*h, cfg);
    };
  });
}

}  // namespace dtppo::cli
