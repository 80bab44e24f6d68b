// The two action -> velocity mappings (sim/velocity_action.h) and that the flight uses the configured one.
#include <gtest/gtest.h>

#include "sim/quad_flight.h"
#include "sim/velocity_action.h"

namespace dtppo::sim {
namespace {

TEST(simVelocityAction, VelocityAviaryTakesDirectionFromXyzAndSpeedFromA3) {
  const double a[4] = {3, 0, 4, -0.5};
  const Eigen::Vector3d v = target_velocity(a, 2.0, ActionMapping::VelocityAviary);
  EXPECT_NEAR(v.x(), 2.0 * 0.5 * 0.6, 1e-12);
  EXPECT_NEAR(v.z(), 2.0 * 0.5 * 0.8, 1e-12);
  const double zero[4] = {0, 0, 0, 1};
  EXPECT_EQ(target_velocity(zero, 2.0, ActionMapping::VelocityAviary), Eigen::Vector3d::Zero());
}

TEST(simVelocityAction, PerAxisIsLinearInsideTheUnitBallAndCappedOutside) {
  const double inside[4] = {0.3, -0.4, 0.0, -1.0};  // a3 is not used
  Eigen::Vector3d v = target_velocity(inside, 2.0, ActionMapping::PerAxis);
  EXPECT_NEAR(v.x(), 0.6, 1e-12);
  EXPECT_NEAR(v.y(), -0.8, 1e-12);
  EXPECT_EQ(v.z(), 0.0);
  const double outside[4] = {1, 1, 1, 0};
  v = target_velocity(outside, 2.0, ActionMapping::PerAxis);
  EXPECT_NEAR(v.norm(), 2.0, 1e-12);
  EXPECT_NEAR(v.x(), v.z(), 1e-12);
}

TEST(simVelocityAction, NamesRoundTrip) {
  for (ActionMapping m : {ActionMapping::VelocityAviary, ActionMapping::PerAxis}) {
    ActionMapping back{};
    ASSERT_TRUE(parse_action_mapping(action_mapping_name(m), &back));
    EXPECT_EQ(back, m);
  }
  ActionMapping m{};
  EXPECT_FALSE(parse_action_mapping("velocity", &m));
}

// The same action flown for 3 s under each mapping: the drone settles at that mapping's velocity.
TEST(simVelocityAction, FlightFollowsTheConfiguredMapping) {
  const double a[4] = {0.5, 0.0, 0.0, 1.0};
  for (ActionMapping m : {ActionMapping::VelocityAviary, ActionMapping::PerAxis}) {
    FlightDef f = DefaultFlightDef();
    f.speed_limit = 1.0;
    f.action_mapping = m;
    QuadState s = state_at_rest(Eigen::Vector3d(0, 0, 1));
    DslPidState c;
    double rpm[4];
    for (int k = 0; k < 3 * f.rates.ctrl_hz; ++k) control_step(f, a, s, c, rpm);
    const double want = m == ActionMapping::PerAxis ? 0.5 : 1.0;
    EXPECT_NEAR(s.vel.x(), want, 0.05) << action_mapping_name(m);
    EXPECT_NEAR(s.vel.y(), 0.0, 0.05);
  }
}

}  // namespace
}  // namespace dtppo::sim
