// `dtppo tune`: Ceres / NLopt tuning. `tune sysid` fits the drone model to a
// flight log; `tune map` and `tune reward` are tracked in issue #8.
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

#include "command.h"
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

}  // namespace

void add_tune_command(CLI::App& app, Runner& run) {
  auto* cmd = app.add_subcommand("tune", "Ceres/NLopt tuning: sysid (drone model from a flight log)");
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
}

}  // namespace dtppo::cli
