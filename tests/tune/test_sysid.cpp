// sysid recovers perturbed drone parameters from a log the sim made.
#include <gtest/gtest.h>

#include <cstdio>
#include <random>
#include <sstream>

#include "sim/quad_dynamics.h"
#include "tune/sysid.h"

using namespace dtppo;

namespace {

// The "true" drone: mass +15%, kf -8%, km +6%, inertia +10/-5/+12%.
sim::DroneParams perturbed() {
  sim::DroneParams p = sim::DefaultCf2x();
  p.mass *= 1.15;
  p.kf *= 0.92;
  p.km *= 1.06;
  p.ixx *= 1.10;
  p.iyy *= 0.95;
  p.izz *= 1.12;
  return p;
}

// A system-identification flight: DSLPIDControl tracking changing velocity
// commands, plus a per-motor RPM dither so roll, pitch and yaw are all excited.
std::vector<sim::TraceRow> make_log(const sim::DroneParams& truth, double vel_noise, double rate_noise,
                                    int steps) {
  sim::FlightDef f = sim::DefaultFlightDef();
  f.drone = truth;
  f.speed_limit = 1.0;
  sim::QuadState s = sim::state_at_rest({0, 0, 1});
  sim::DslPidState c;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> nv(0, vel_noise), nr(0, rate_noise);
  double action[4] = {0, 0, 0, 0};
  std::vector<sim::TraceRow> log;
  for (int k = 0; k < steps; ++k) {
    if (k % 60 == 0)
      for (double& a : action) a = u(rng);
    sim::TraceRow row;
    row.t = k * f.rates.ctrl_dt();
    row.state = s;
    for (int i = 0; i < 3; ++i) {
      row.state.vel[i] += vel_noise > 0 ? nv(rng) : 0.0;
      row.state.body_rates[i] += rate_noise > 0 ? nr(rng) : 0.0;
    }
    double rpm[4];
    sim::control_rpm(f, action, s, c, rpm);
    for (double& r : rpm) r += 300 * u(rng);
    for (int i = 0; i < 4; ++i) row.rpm[static_cast<std::size_t>(i)] = rpm[i];
    for (int j = 0; j < f.rates.substeps_per_ctrl(); ++j)
      sim::dyn_substep(f.drone, rpm, f.rates.physics_dt(), s);
    log.push_back(row);
  }
  return log;
}

tune::SysidDef def_with_measured_mass(const sim::DroneParams& truth) {
  tune::SysidDef d = tune::DefaultSysidDef();
  d.initial.mass = truth.mass;  // weighed
  return d;
}

double truth_of(const sim::DroneParams& p, const std::string& n) {
  if (n == "kf") return p.kf;
  if (n == "km") return p.km;
  if (n == "ixx") return p.ixx;
  if (n == "iyy") return p.iyy;
  return p.izz;
}

}  // namespace

TEST(Sysid, NoiseFreeLogRecoversParametersWithinOnePercent) {
  const auto truth = perturbed();
  const auto r = tune::fit_drone_model(def_with_measured_mass(truth), make_log(truth, 0, 0, 1200));
  EXPECT_TRUE(r.converged) << r.summary;
  ASSERT_EQ(r.parameters.size(), 5u);
  for (const auto& p : r.parameters) {
    const double t = truth_of(truth, p.name);
    std::printf("noise-free  %-4s fit/true - 1 = %+.2e\n", p.name.c_str(), p.value / t - 1.0);
    EXPECT_NEAR(p.value / t, 1.0, 0.01) << p.name;
    EXPECT_GT(std::abs(p.initial / t - 1.0), 0.04) << p.name << ": the test must start away from the truth";
  }
  EXPECT_LT(r.rms_vel_after, 1e-3 * r.rms_vel_before);
}

TEST(Sysid, NoisyLogRecoversParametersWithinTheReportedUncertainty) {
  const auto truth = perturbed();
  const auto r = tune::fit_drone_model(def_with_measured_mass(truth), make_log(truth, 2e-4, 2e-3, 2400));
  for (const auto& p : r.parameters) {
    const double t = truth_of(truth, p.name);
    std::printf("noisy       %-4s fit/true - 1 = %+.2e  sigma/true = %.2e  |err|/sigma = %.2f\n",
                p.name.c_str(), p.value / t - 1.0, p.stddev / t, std::abs(p.value - t) / p.stddev);
    EXPECT_GT(p.stddev, 0.0) << p.name;
    EXPECT_LT(p.stddev / t, 0.05) << p.name << ": the uncertainty must be informative";
    EXPECT_LT(std::abs(p.value - t), 3 * p.stddev) << p.name << " = " << p.value << " +- " << p.stddev;
  }
}

TEST(Sysid, MassAndKfTogetherAreReportedAsNotIdentifiable) {
  auto d = tune::DefaultSysidDef();
  d.free = {"mass", "kf"};
  const auto log = make_log(perturbed(), 0, 0, 200);
  try {
    tune::fit_drone_model(d, log);
    FAIL() << "expected an identifiability error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("not separately identifiable"), std::string::npos) << e.what();
  }
}

TEST(Sysid, HoverOnlyLogCannotIdentifyInertia) {
  // At rest with equal RPMs nothing rotates: the inertias have no information.
  std::vector<sim::TraceRow> log;
  sim::QuadState s = sim::state_at_rest({0, 0, 1});
  const auto p = sim::DefaultCf2x();
  for (int k = 0; k < 100; ++k) {
    sim::TraceRow row;
    row.t = k / 240.0;
    row.state = s;
    row.rpm = {p.hover_rpm(), p.hover_rpm(), p.hover_rpm(), p.hover_rpm()};
    sim::dyn_substep(p, row.rpm.data(), 1 / 240.0, s);
    log.push_back(row);
  }
  auto d = tune::DefaultSysidDef();
  d.free = {"ixx"};
  EXPECT_THROW(tune::fit_drone_model(d, log), std::runtime_error);
}

TEST(Sysid, BadInputIsAClearError) {
  const auto log = make_log(perturbed(), 0, 0, 100);
  auto d = tune::DefaultSysidDef();
  d.free = {"wingspan"};
  EXPECT_THROW(tune::fit_drone_model(d, log), std::invalid_argument);
  d = tune::DefaultSysidDef();
  d.max_iterations = 0;
  EXPECT_THROW(tune::fit_drone_model(d, log), std::invalid_argument);
  d = tune::DefaultSysidDef();
  EXPECT_THROW(tune::fit_drone_model(d, std::vector<sim::TraceRow>(log.begin(), log.begin() + 5)),
               std::invalid_argument);
  auto nan_log = log;
  nan_log[50].state.vel[1] = std::nan("");
  EXPECT_THROW(tune::fit_drone_model(d, nan_log), std::invalid_argument);
  d.rates.ctrl_hz = 48;  // the log is 240 Hz: no consecutive rows at 48 Hz
  EXPECT_THROW(tune::fit_drone_model(d, log), std::invalid_argument);

  std::istringstream missing("t,x,y,z\n0,0,0,1\n");
  EXPECT_THROW(tune::read_flight_log(missing, "log.csv"), std::invalid_argument);
}

TEST(Sysid, ReadsTheTraceCsvFormat) {
  std::ostringstream csv;
  sim::write_trace_csv(csv, make_log(perturbed(), 0, 0, 20));
  std::istringstream in(csv.str());
  const auto rows = tune::read_flight_log(in, "trace.csv");
  ASSERT_EQ(rows.size(), 20u);
  EXPECT_NEAR(rows[5].t, 5 / 240.0, 1e-15);
  EXPECT_GT(rows[5].rpm[0], 1000);
}
