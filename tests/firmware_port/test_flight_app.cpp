// The flight app on a fake HAL (scripted link bytes, manual clock): decisions,
// neighbour assembly, holds, stale ticks, policy errors, deadlines, the
// link-timeout safe action, heartbeats, status and shutdown.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <deque>
#include <vector>

#include "dtppo/fw/flight_app.h"
#include "dtppo/fw/ned.h"

using namespace dtppo::fw;

namespace {

struct FakeHal {
  uint64_t now = 1000;
  std::deque<uint8_t> in;
  std::vector<uint8_t> out;
  bool closed = false;
  uint32_t cycle = 0;
  uint64_t step_cost_us = 0;  // the fake policy advances the clock this much
  std::vector<std::string> logs;

  Hal hal() {
    Hal h;
    h.ctx = this;
    h.now_us = [](void* c) { return static_cast<FakeHal*>(c)->now; };
    h.link_read = [](void* c, uint8_t* buf, uint32_t cap, uint32_t timeout_us) -> int32_t {
      auto* f = static_cast<FakeHal*>(c);
      if (f->in.empty()) {
        if (f->closed) return -1;
        f->now += timeout_us;  // waited for nothing
        return 0;
      }
      uint32_t n = 0;
      while (n < cap && !f->in.empty()) {
        buf[n++] = f->in.front();
        f->in.pop_front();
      }
      return static_cast<int32_t>(n);
    };
    h.link_write = [](void* c, const uint8_t* buf, uint32_t len) -> int32_t {
      auto* f = static_cast<FakeHal*>(c);
      f->out.insert(f->out.end(), buf, buf + len);
      return 0;
    };
    h.log = [](void* c, const char* line) { static_cast<FakeHal*>(c)->logs.emplace_back(line); };
    h.cycles = [](void* c) { return static_cast<FakeHal*>(c)->cycle; };
    h.cycles_hz = 1000000;
    return h;
  }
};

// A policy that records what it saw and returns a fixed action (or an error).
struct Recorder {
  FakeHal* hal = nullptr;
  int steps = 0, resets = 0;
  int32_t error = 0;
  float action0 = 0.5f;
  DecisionInput last{};
  Policy policy() {
    Policy p;
    p.ctx = this;
    p.step = [](void* c, const DecisionInput& in, float a[kActDim]) -> int32_t {
      auto* r = static_cast<Recorder*>(c);
      r->last = in;
      ++r->steps;
      r->hal->now += r->hal->step_cost_us;
      r->hal->cycle += 1000;
      for (int j = 0; j < kActDim; ++j) a[j] = r->action0 / static_cast<float>(j + 1);
      return r->error;
    };
    p.reset = [](void* c) { ++static_cast<Recorder*>(c)->resets; };
    p.name = "recorder";
    return p;
  }
};

class App : public ::testing::Test {
 protected:
  App() : tx(9) {
    rec.hal = &fake;
    cfg.link_timeout_us = 100000;
    cfg.heartbeat_period_us = 50000;
    cfg.deadline_us = 5000;
  }
  void start() { app = std::make_unique<FlightApp>(fake.hal(), rec.policy(), cfg); }
  void send(const Message& m) {
    uint8_t w[kMaxWireFrame];
    const size_t n = tx.encode(m, w, sizeof w);
    ASSERT_GT(n, 0u);
    fake.in.insert(fake.in.end(), w, w + n);
  }
  void send_bytes(const std::vector<uint8_t>& b) { fake.in.insert(fake.in.end(), b.begin(), b.end()); }
  void sensor(uint32_t tick, int n_nb, uint8_t flags = 0, float obs0 = 1.0f) {
    Message m;
    m.header.type = MsgType::kSensor;
    m.sensor = SensorFrame{};
    m.sensor.tick = tick;
    m.sensor.n_neighbors = static_cast<uint8_t>(n_nb);
    m.sensor.flags = flags;
    m.sensor.obs[0] = obs0;
    m.sensor.last_reward = 0.25f;
    send(m);
  }
  void neighbor(uint32_t tick, int slot, uint8_t exists = 1, uint8_t flags = 0) {
    Message m;
    m.header.type = MsgType::kNeighbor;
    m.neighbor = NeighborFrame{};
    m.neighbor.tick = tick;
    m.neighbor.slot = static_cast<uint8_t>(slot);
    m.neighbor.exists = exists;
    m.neighbor.flags = flags;
    if (exists) {
      m.neighbor.obs[1] = 10.0f + static_cast<float>(slot);
      m.neighbor.rel_pos[0] = 1.0f + static_cast<float>(slot);
    }
    send(m);
  }
  void command(Command c) {
    Message m;
    m.header.type = MsgType::kCommand;
    m.command = CommandFrame{};
    m.command.command = c;
    send(m);
  }
  // Runs the app until its input is consumed (plus `extra_us` of idle time).
  void pump(uint64_t extra_us = 0) {
    while (!fake.in.empty() && app->poll(1000)) {
    }
    const uint64_t until = fake.now + extra_us;
    while (fake.now < until && app->poll(1000)) {
    }
  }
  // Every frame the firmware wrote since the last call, heartbeats dropped unless asked for.
  std::vector<Message> replies(bool with_heartbeats = false) {
    std::vector<Message> r;
    for (uint8_t b : fake.out) {
      const auto ev = rx.push(b);
      EXPECT_NE(ev, LinkReceiver::Event::kRejected);
      if (ev == LinkReceiver::Event::kMessage &&
          (with_heartbeats || rx.message().header.type != MsgType::kHeartbeat))
        r.push_back(rx.message());
    }
    fake.out.clear();
    return r;
  }
  uint32_t rejected(Reject r) const { return app->link_counters().rejected[static_cast<int>(r)]; }

  FakeHal fake;
  Recorder rec;
  AppConfig cfg;
  LinkSender tx;
  LinkReceiver rx;
  std::unique_ptr<FlightApp> app;
};

}  // namespace

TEST_F(App, DecidesWithNeighboursInSlotOrder) {
  start();
  neighbor(0, 0, 1, kSensorEpisodeStart);
  neighbor(0, 1, 0, kSensorEpisodeStart);  // padding slot
  neighbor(0, 2, 1, kSensorEpisodeStart);
  sensor(0, 3, kSensorEpisodeStart);
  pump();
  auto r = replies();
  ASSERT_EQ(r.size(), 1u);
  ASSERT_EQ(r[0].header.type, MsgType::kSetpoint);
  EXPECT_EQ(r[0].setpoint.tick, 0u);
  EXPECT_EQ(r[0].setpoint.status, SetpointStatus::kOk);
  EXPECT_EQ(r[0].setpoint.action[0], 0.5f);
  EXPECT_EQ(r[0].setpoint.action[3], 0.125f);
  EXPECT_EQ(r[0].setpoint.step_cycles, 1000u);
  EXPECT_EQ(rec.steps, 1);
  EXPECT_EQ(rec.resets, 1);  // episode start
  const DecisionInput& in = rec.last;
  EXPECT_EQ(in.agents[0].exists, 1);
  EXPECT_EQ(in.agents[0].obs[0], 1.0f);
  EXPECT_EQ(in.agents[0].prev_reward, 0.25f);
  EXPECT_EQ(in.agents[0].rel_pos[0], 0.0f);
  EXPECT_EQ(in.agents[1].exists, 1);
  EXPECT_EQ(in.agents[1].obs[1], 10.0f);
  EXPECT_EQ(in.agents[1].rel_pos[0], 1.0f);
  EXPECT_EQ(in.agents[2].exists, 0);
  EXPECT_EQ(in.agents[3].exists, 1);
  EXPECT_EQ(in.agents[3].obs[1], 12.0f);
  EXPECT_EQ(in.agents[4].exists, 0);
  EXPECT_EQ(in.agents[4].obs[1], 0.0f);
  EXPECT_EQ(app->counters().decisions, 1u);
  EXPECT_EQ(app->state(), FwState::kRun);
}

TEST_F(App, MissingNeighbourHoldsTheLastAction) {
  start();
  sensor(0, 0, kSensorEpisodeStart);
  neighbor(1, 0);
  sensor(1, 2);  // slot 1 never came
  neighbor(2, 0);
  neighbor(2, 1);
  sensor(2, 2);
  pump();
  auto r = replies();
  ASSERT_EQ(r.size(), 3u);
  EXPECT_EQ(r[1].setpoint.status, SetpointStatus::kHold);
  EXPECT_EQ(r[1].setpoint.tick, 1u);
  EXPECT_EQ(r[1].setpoint.action[0], 0.5f);  // repeated
  EXPECT_EQ(r[2].setpoint.status, SetpointStatus::kOk);
  EXPECT_EQ(rec.steps, 2);
  EXPECT_EQ(app->counters().holds, 1u);
}

TEST_F(App, NeighbourOfAnotherTickDoesNotCount) {
  start();
  sensor(0, 0, kSensorEpisodeStart);
  neighbor(5, 0);  // for a later tick
  sensor(1, 1);
  pump();
  auto r = replies();
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[1].setpoint.status, SetpointStatus::kHold);
}

TEST_F(App, DuplicatedSlotAndStaleTicksAreRejected) {
  start();
  sensor(0, 0, kSensorEpisodeStart);
  sensor(3, 0);
  sensor(3, 0);    // same tick again (new seq): stale
  sensor(2, 0);    // older tick: stale
  neighbor(2, 0);  // neighbour for a decided tick: stale
  neighbor(4, 0);
  neighbor(4, 0);  // second frame for the same slot
  sensor(4, 1);
  pump();
  auto r = replies();
  ASSERT_EQ(r.size(), 3u);
  EXPECT_EQ(r[2].setpoint.tick, 4u);
  EXPECT_EQ(r[2].setpoint.status, SetpointStatus::kOk);
  EXPECT_EQ(rejected(Reject::kStale), 3u);
  EXPECT_EQ(rejected(Reject::kDuplicate), 1u);
  EXPECT_EQ(rec.steps, 3);
}

TEST_F(App, BadFramesAreNeverActedOn) {
  start();
  sensor(0, 0, kSensorEpisodeStart);
  pump();
  replies();
  // A corrupted sensor frame: flip a payload bit on the wire.
  Message m;
  m.header.type = MsgType::kSensor;
  m.sensor = SensorFrame{};
  m.sensor.tick = 1;
  uint8_t w[kMaxWireFrame];
  size_t n = tx.encode(m, w, sizeof w);
  w[n / 2] ^= 0x01;
  if (w[n / 2] == 0) w[n / 2] = 0x02;
  send_bytes(std::vector<uint8_t>(w, w + n));
  // A duplicate: the same bytes twice.
  m.sensor.tick = 2;
  n = tx.encode(m, w, sizeof w);
  send_bytes(std::vector<uint8_t>(w, w + n));
  send_bytes(std::vector<uint8_t>(w, w + n));
  pump();
  auto r = replies();
  ASSERT_EQ(r.size(), 1u);  // only tick 2, once
  EXPECT_EQ(r[0].setpoint.tick, 2u);
  EXPECT_EQ(rec.steps, 2);
  const LinkCounters& c = app->link_counters();
  EXPECT_EQ(c.rejected[static_cast<int>(Reject::kCrc)] + c.rejected[static_cast<int>(Reject::kCobs)], 1u);
  EXPECT_EQ(c.rejected[static_cast<int>(Reject::kDuplicate)], 1u);
}

TEST_F(App, PolicyErrorCommandsTheSafeAction) {
  start();
  rec.error = 7;
  sensor(0, 0, kSensorEpisodeStart);
  pump();
  auto r = replies();
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].setpoint.status, SetpointStatus::kPolicyError);
  EXPECT_EQ(r[0].setpoint.policy_error, 7);
  for (float v : r[0].setpoint.action) EXPECT_EQ(v, 0.0f);
  EXPECT_EQ(app->counters().policy_errors, 1u);
  // A NaN action is an error too, never sent.
  rec.error = 0;
  rec.action0 = std::nanf("");
  sensor(1, 0);
  pump();
  r = replies();
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].setpoint.status, SetpointStatus::kPolicyError);
  EXPECT_EQ(r[0].setpoint.action[0], 0.0f);
}

TEST_F(App, DeadlinesAndWorstStepTime) {
  start();
  fake.step_cost_us = 2000;
  sensor(0, 0, kSensorEpisodeStart);
  pump();
  fake.step_cost_us = 9000;  // over the 5000 us deadline
  sensor(1, 0);
  pump();
  EXPECT_EQ(app->counters().missed_deadlines, 1u);
  EXPECT_EQ(app->counters().worst_step_us, 9000u);
  EXPECT_EQ(app->counters().worst_step_cycles, 1000u);
  auto r = replies();
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[1].setpoint.step_us, 9000u);
}

TEST_F(App, LinkTimeoutCommandsZeroVelocityThenRecovers) {
  start();
  sensor(0, 0, kSensorEpisodeStart);
  pump(99000);  // just inside the timeout
  EXPECT_EQ(app->state(), FwState::kRun);
  auto r = replies();
  ASSERT_EQ(r.size(), 1u);
  pump(2000);
  EXPECT_EQ(app->state(), FwState::kSafe);
  r = replies();
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].setpoint.status, SetpointStatus::kSafeTimeout);
  for (float v : r[0].setpoint.action) EXPECT_EQ(v, 0.0f);
  // Safe setpoints repeat every heartbeat period while the link is down.
  pump(120000);
  r = replies();
  EXPECT_GE(r.size(), 2u);
  for (const Message& m : r) EXPECT_EQ(m.setpoint.status, SetpointStatus::kSafeTimeout);
  EXPECT_EQ(app->counters().link_timeouts, 1u);
  // Back: the policy's temporal state restarts.
  const int resets = rec.resets;
  sensor(1, 0);
  pump();
  r = replies();
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].setpoint.status, SetpointStatus::kOk);
  EXPECT_EQ(rec.resets, resets + 1);
  EXPECT_EQ(app->state(), FwState::kRun);
}

TEST_F(App, HeartbeatsOnlyDoNotKeepTheLinkAlive) {
  start();
  sensor(0, 0, kSensorEpisodeStart);
  pump();
  for (int i = 0; i < 5; ++i) {
    Message m;
    m.header.type = MsgType::kHeartbeat;
    m.heartbeat = Heartbeat{};
    send(m);
    pump(30000);
  }
  EXPECT_EQ(app->state(), FwState::kSafe);
  EXPECT_EQ(app->counters().heartbeats_rx, 5u);
}

TEST_F(App, SendsHeartbeatsFromBoot) {
  start();
  pump(160000);
  auto r = replies(true);
  ASSERT_GE(r.size(), 3u);
  for (const Message& m : r) {
    EXPECT_EQ(m.header.type, MsgType::kHeartbeat);
    EXPECT_EQ(m.heartbeat.state, static_cast<uint8_t>(FwState::kBoot));
    EXPECT_EQ(m.heartbeat.cycles_hz, 1000000u);
  }
  EXPECT_EQ(app->state(), FwState::kBoot);  // no timeout before the first sensor frame
}

TEST_F(App, StatusResetAndShutdown) {
  start();
  sensor(0, 0, kSensorEpisodeStart);
  sensor(1, 0);
  command(Command::kResetEpisode);
  sensor(0, 0);  // ticks restart after a reset command
  Message sp;
  sp.header.type = MsgType::kSetpoint;  // not accepted by the firmware
  sp.setpoint = SetpointFrame{};
  send(sp);
  command(Command::kRequestStatus);
  command(Command::kShutdown);
  sensor(5, 0);  // after shutdown: never processed
  pump();
  EXPECT_FALSE(app->poll(0));
  EXPECT_TRUE(app->shutdown_requested());
  auto r = replies();
  ASSERT_EQ(r.size(), 5u);
  EXPECT_EQ(r[2].setpoint.tick, 0u);
  ASSERT_EQ(r[3].header.type, MsgType::kStatus);
  EXPECT_EQ(r[3].status.app.decisions, 3u);
  EXPECT_EQ(r[3].status.link.rejected[static_cast<int>(Reject::kUnexpected)], 1u);
  EXPECT_EQ(r[3].status.link.ok, 6u);
  ASSERT_EQ(r[4].header.type, MsgType::kStatus);
  EXPECT_EQ(rec.resets, 2);
  EXPECT_EQ(rec.steps, 3);
}

TEST_F(App, RunReturnsWhenTheLinkCloses) {
  start();
  sensor(0, 0, kSensorEpisodeStart);
  fake.closed = true;
  EXPECT_EQ(app->run(), 2);
  command(Command::kShutdown);
  FakeHal f2;
  Recorder r2;
  r2.hal = &f2;
  FlightApp a2(f2.hal(), r2.policy(), cfg);
  uint8_t w[kMaxWireFrame];
  Message m;
  m.header.type = MsgType::kCommand;
  m.command = CommandFrame{};
  m.command.command = Command::kShutdown;
  const size_t n = tx.encode(m, w, sizeof w);
  f2.in.insert(f2.in.end(), w, w + n);
  EXPECT_EQ(a2.run(), 0);
}

TEST(TestPolicy, DeterministicAndResettable) {
  TestPolicyState st;
  const Policy p = make_test_policy(&st);
  DecisionInput in{};
  in.agents[0].exists = 1;
  for (int i = 0; i < kObsDim; ++i) in.agents[0].obs[i] = 0.1f * static_cast<float>(i % 7);
  float a[kActDim], b[kActDim];
  ASSERT_EQ(p.step(p.ctx, in, a), 0);
  ASSERT_EQ(p.step(p.ctx, in, b), 0);
  EXPECT_NE(std::memcmp(a, b, sizeof a), 0);  // the step counter is state
  p.reset(p.ctx);
  ASSERT_EQ(p.step(p.ctx, in, b), 0);
  EXPECT_EQ(std::memcmp(a, b, sizeof a), 0);
  for (float v : a) EXPECT_TRUE(v >= -1.0f && v <= 1.0f);
}

TEST(Ned, AxesAndRoundTrip) {
  const Vec3f enu{1.0f, 2.0f, 3.0f};  // 1 m east, 2 m north, 3 m up
  const Vec3f ned = ned_from_enu(enu);
  EXPECT_EQ(ned.x, 2.0f);   // north
  EXPECT_EQ(ned.y, 1.0f);   // east
  EXPECT_EQ(ned.z, -3.0f);  // down
  const Vec3f back = enu_from_ned(ned);
  EXPECT_EQ(back.x, enu.x);
  EXPECT_EQ(back.y, enu.y);
  EXPECT_EQ(back.z, enu.z);
}

constexpr std::uint32_t kAviary = kActionMappingVelocityAviary;

TEST(Ned, Px4VelocitySetpointFromAction) {
  // Climb at full speed: ENU +z is NED -z.
  const float up[4] = {0.0f, 0.0f, 0.5f, 1.0f};
  Vec3f v = px4_velocity_setpoint_ned(up, 0.25f, kAviary);
  EXPECT_FLOAT_EQ(v.z, -0.25f);
  EXPECT_FLOAT_EQ(v.x, 0.0f);
  // East at half speed: NED y.
  const float east[4] = {1.0f, 0.0f, 0.0f, -0.5f};
  v = px4_velocity_setpoint_ned(east, 0.25f, kAviary);
  EXPECT_FLOAT_EQ(v.y, 0.125f);
  EXPECT_FLOAT_EQ(v.x, 0.0f);
  // North-east diagonal keeps its speed.
  const float ne[4] = {1.0f, 1.0f, 0.0f, 1.0f};
  v = px4_velocity_setpoint_ned(ne, 1.0f, kAviary);
  EXPECT_NEAR(std::sqrt(v.x * v.x + v.y * v.y), 1.0f, 1e-6f);
  EXPECT_NEAR(v.x, v.y, 1e-7f);
  // The safe action (zeros) is zero velocity.
  const float zero[4] = {};
  v = px4_velocity_setpoint_ned(zero, 1.0f, kAviary);
  EXPECT_EQ(v.x, 0.0f);
  EXPECT_EQ(v.y, 0.0f);
  EXPECT_EQ(v.z, 0.0f);
}

TEST(Ned, Px4VelocitySetpointPerAxis) {
  constexpr std::uint32_t kPerAxis = kActionMappingPerAxis;
  // Linear inside the unit ball, a3 ignored: half speed east, a quarter up.
  const float a[4] = {0.5f, 0.0f, 0.25f, -1.0f};
  Vec3f v = px4_velocity_setpoint_ned(a, 2.0f, kPerAxis);
  EXPECT_FLOAT_EQ(v.y, 1.0f);   // east
  EXPECT_FLOAT_EQ(v.z, -0.5f);  // up is NED -z
  EXPECT_FLOAT_EQ(v.x, 0.0f);
  // Outside it, the speed is capped at the limit and the direction kept.
  const float far[4] = {1.0f, 1.0f, 1.0f, 0.0f};
  v = px4_velocity_setpoint_ned(far, 1.0f, kPerAxis);
  EXPECT_NEAR(std::sqrt(v.x * v.x + v.y * v.y + v.z * v.z), 1.0f, 1e-6f);
  EXPECT_NEAR(v.x, -v.z, 1e-7f);
  // The VelocityAviary reading of the same action differs: its speed comes from a3.
  EXPECT_NEAR(px4_velocity_setpoint_ned(a, 2.0f, kAviary).y, 2.0f * 0.5f / std::sqrt(0.3125f), 1e-6f);
}
