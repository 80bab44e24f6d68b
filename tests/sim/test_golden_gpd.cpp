// The quadrotor against gym-pybullet-drones' own trajectories (tests/data/gpd).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "golden_data.h"
#include "sim/quad_dynamics.h"
#include "sim/velocity_action.h"

namespace dtppo::sim {
namespace {

using testing::GoldenRow;
using testing::load_golden;

FlightDef flight_at(int ctrl_hz) {
  FlightDef f = DefaultFlightDef();
  f.rates.ctrl_hz = ctrl_hz;
  f.rates.decision_hz = ctrl_hz;
  f.speed_limit = gpd_speed_limit(f.drone.max_speed_kmh);
  return f;
}

struct Errors {
  double pos = 0, vel = 0, quat = 0, rates = 0, rpy = 0, rpm = 0;
};

void accumulate(Errors& e, const QuadState& a, const QuadState& b) {
  e.pos = std::max(e.pos, (a.pos - b.pos).cwiseAbs().maxCoeff());
  e.vel = std::max(e.vel, (a.vel - b.vel).cwiseAbs().maxCoeff());
  e.quat = std::max(e.quat, (a.quat - b.quat).cwiseAbs().maxCoeff());
  e.rates = std::max(e.rates, (a.body_rates - b.body_rates).cwiseAbs().maxCoeff());
  e.rpy = std::max(e.rpy, (a.rpy - b.rpy).cwiseAbs().maxCoeff());
}

void print(const char* what, const Errors& e) {
  std::printf("%-34s pos %.3g m  vel %.3g  quat %.3g  rates %.3g  rpy %.3g  rpm %.3g\n", what, e.pos, e.vel,
              e.quat, e.rates, e.rpy, e.rpm);
}

// Free-running closed loop from rest at (0,0,1) over the first `steps` rows.
Errors free_run(const std::vector<GoldenRow>& g, int ctrl_hz, size_t steps) {
  const FlightDef f = flight_at(ctrl_hz);
  QuadState s = state_at_rest({0, 0, 1});
  DslPidState c;
  Errors e;
  for (size_t k = 0; k < std::min(steps, g.size()); ++k) {
    accumulate(e, s, g[k].state);
    double rpm[4];
    control_step(f, g[k].action.data(), s, c, rpm);
    for (int i = 0; i < 4; ++i) e.rpm = std::max(e.rpm, std::fabs(rpm[i] - g[k].rpm[i]));
  }
  return e;
}

// Teacher forcing: start from row k, apply rpm_k, expect row k+1.
Errors one_step(const std::vector<GoldenRow>& g, int ctrl_hz) {
  const FlightDef f = flight_at(ctrl_hz);
  Errors e;
  for (size_t k = 0; k + 1 < g.size(); ++k) {
    QuadState s = g[k].state;
    for (int i = 0; i < f.rates.substeps_per_ctrl(); ++i)
      dyn_substep(f.drone, g[k].rpm, f.rates.physics_dt(), s);
    accumulate(e, s, g[k + 1].state);
  }
  return e;
}

// The controller fed the golden rows in order.
Errors controller_fed(const std::vector<GoldenRow>& g, int ctrl_hz) {
  const FlightDef f = flight_at(ctrl_hz);
  DslPidState c;
  Errors e;
  for (const auto& row : g) {
    double rpm[4];
    control_rpm(f, row.action.data(), row.state, c, rpm);
    for (int i = 0; i < 4; ++i) e.rpm = std::max(e.rpm, std::fabs(rpm[i] - row.rpm[i]));
    const Eigen::Vector3d tv = target_velocity(row.action.data(), f.speed_limit);
    e.vel = std::max(e.vel, (tv - row.target_vel).cwiseAbs().maxCoeff());
  }
  return e;
}

TEST(simGoldenGpd, FreeRunning240HzFullFiveSeconds) {
  for (const char* name : {"golden_c240_hover.csv", "golden_c240_forward.csv"}) {
    const auto g = load_golden(name);
    ASSERT_EQ(g.size(), 1200u);
    const Errors e = free_run(g, 240, g.size());
    print(name, e);
    EXPECT_LE(e.pos, 1e-9) << name;
    EXPECT_LE(e.rpm, 1e-6) << name;
  }
}

TEST(simGoldenGpd, OneControlStepFromEachRow48Hz) {
  for (const char* name : {"golden_hover.csv", "golden_forward.csv", "golden_c240_forward.csv"}) {
    const auto g = load_golden(name);
    const Errors e = one_step(g, name[7] == 'c' ? 240 : 48);
    print(name, e);
    EXPECT_LE(e.pos, 1e-12) << name;
    EXPECT_LE(e.vel, 1e-12) << name;
    EXPECT_LE(e.quat, 1e-12) << name;
    EXPECT_LE(e.rates, 1e-12) << name;
  }
}

TEST(simGoldenGpd, ControllerFedGoldenRows) {
  for (const char* name :
       {"golden_hover.csv", "golden_forward.csv", "golden_c240_hover.csv", "golden_c240_forward.csv"}) {
    const auto g = load_golden(name);
    const Errors e = controller_fed(g, name[7] == 'c' ? 240 : 48);
    print(name, e);
    EXPECT_LE(e.rpm, 1e-6) << name;
    EXPECT_LE(e.vel, 1e-15) << name;  // target velocity
  }
}

TEST(simGoldenGpd, FreeRunning48HzFirstHalfSecond) {
  for (const char* name : {"golden_hover.csv", "golden_forward.csv"}) {
    const auto g = load_golden(name);
    const Errors e = free_run(g, 48, 24);  // 0.5 s at 48 Hz
    print(name, e);
    EXPECT_LE(e.pos, 1e-9) << name;
  }
}

}  // namespace
}  // namespace dtppo::sim
