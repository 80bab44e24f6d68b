#include "dtppo/fw/flight_app.h"

#include <cstring>

namespace dtppo::fw {

FlightApp::FlightApp(const Hal& hal, const Policy& policy, const AppConfig& cfg)
    : hal_(hal), policy_(policy), cfg_(cfg), tx_(cfg.session) {
  next_heartbeat_us_ = hal_.now_us(hal_.ctx);
}

void FlightApp::log(const char* line) {
  if (hal_.log) hal_.log(hal_.ctx, line);
}

int FlightApp::run() {
  log("flight app: running");
  while (poll(cfg_.heartbeat_period_us)) {
  }
  return shutdown_ ? 0 : 2;
}

bool FlightApp::poll(uint32_t wait_us) {
  if (shutdown_ || closed_) return false;
  // Do not sleep past the next timer.
  const uint64_t now = hal_.now_us(hal_.ctx);
  uint64_t until = next_heartbeat_us_;
  const uint64_t timeout_at = last_sensor_us_ + cfg_.link_timeout_us + 1;  // timers() fires after `>`
  if (state_ == FwState::kRun && timeout_at < until) until = timeout_at;
  if (state_ == FwState::kSafe && next_safe_us_ < until) until = next_safe_us_;
  uint32_t wait = wait_us;
  if (until <= now) {
    wait = 0;
  } else if (until - now < wait) {
    wait = static_cast<uint32_t>(until - now);
  }
  uint8_t buf[64];
  const int32_t n = hal_.link_read(hal_.ctx, buf, sizeof buf, wait);
  if (n < 0) {
    closed_ = true;
    log("flight app: link closed");
    return false;
  }
  for (int32_t i = 0; i < n && !shutdown_; ++i) {
    if (rx_.push(buf[i]) == LinkReceiver::Event::kMessage) on_message(rx_.message());
  }
  if (!shutdown_) timers();
  return !shutdown_;
}

void FlightApp::timers() {
  const uint64_t now = hal_.now_us(hal_.ctx);
  if (state_ == FwState::kRun && now - last_sensor_us_ > cfg_.link_timeout_us) {
    state_ = FwState::kSafe;
    ++app_.link_timeouts;
    next_safe_us_ = now;
    log("flight app: link timeout, safe action");
  }
  if (state_ == FwState::kSafe && now >= next_safe_us_) {
    const float zero[kActDim] = {};
    std::memcpy(last_action_, zero, sizeof last_action_);
    ++app_.safe_setpoints;
    send_setpoint(last_tick_, SetpointStatus::kSafeTimeout, zero, 0, 0, 0);
    next_safe_us_ = now + cfg_.heartbeat_period_us;
  }
  if (now >= next_heartbeat_us_) {
    send_heartbeat();
    next_heartbeat_us_ = now + cfg_.heartbeat_period_us;
  }
}

void FlightApp::on_message(const Message& m) {
  switch (m.header.type) {
    case MsgType::kSensor: on_sensor(m.sensor); break;
    case MsgType::kNeighbor: on_neighbor(m.neighbor); break;
    case MsgType::kCommand: on_command(m.command); break;
    case MsgType::kHeartbeat: ++app_.heartbeats_rx; break;
    default: rx_.count_reject(Reject::kUnexpected); break;  // setpoint/status go the other way
  }
}

void FlightApp::reset_episode() {
  have_last_tick_ = false;
  have_mask_ = 0;
  std::memset(last_action_, 0, sizeof last_action_);
  if (policy_.reset) policy_.reset(policy_.ctx);
}

void FlightApp::on_neighbor(const NeighborFrame& n) {
  const bool start = (n.flags & kSensorEpisodeStart) != 0;
  if (!start && have_last_tick_ && static_cast<int32_t>(n.tick - last_tick_) <= 0) {
    rx_.count_reject(Reject::kStale);
    return;
  }
  if (n.tick != pending_tick_ || have_mask_ == 0) {
    pending_tick_ = n.tick;
    have_mask_ = 0;
  }
  const uint8_t bit = static_cast<uint8_t>(1u << n.slot);
  if (have_mask_ & bit) {
    rx_.count_reject(Reject::kDuplicate);  // a second frame for the same tick and slot
    return;
  }
  have_mask_ |= bit;
  neighbors_[n.slot] = n;
}

void FlightApp::on_sensor(const SensorFrame& s) {
  const uint64_t t_in = hal_.now_us(hal_.ctx);
  const bool start = (s.flags & kSensorEpisodeStart) != 0;
  if (!start && have_last_tick_ && static_cast<int32_t>(s.tick - last_tick_) <= 0) {
    rx_.count_reject(Reject::kStale);
    return;
  }
  if (start) {
    // Neighbour frames of this tick arrived before it: keep them across the reset.
    const uint8_t mask = have_mask_;
    reset_episode();
    have_mask_ = mask;
  }
  if (state_ == FwState::kSafe) {
    // Back from a link timeout: the temporal state is stale, start over.
    const uint8_t mask = have_mask_;
    reset_episode();
    have_mask_ = mask;
    log("flight app: link back");
  }
  state_ = FwState::kRun;
  last_sensor_us_ = t_in;
  decide(s, t_in);
  have_last_tick_ = true;
  last_tick_ = s.tick;
  have_mask_ = 0;
}

void FlightApp::decide(const SensorFrame& s, uint64_t t_in) {
  const uint8_t need = static_cast<uint8_t>((1u << s.n_neighbors) - 1u);
  if ((s.n_neighbors > 0 && pending_tick_ != s.tick) || (have_mask_ & need) != need) {
    ++app_.holds;
    send_setpoint(s.tick, SetpointStatus::kHold, last_action_, 0, 0, 0);
    return;
  }
  in_.tick = s.tick;
  in_.episode_start = (s.flags & kSensorEpisodeStart) != 0;
  AgentInput& self = in_.agents[0];
  std::memcpy(self.obs, s.obs, sizeof self.obs);
  std::memset(self.rel_pos, 0, sizeof self.rel_pos);
  std::memset(self.rel_vel, 0, sizeof self.rel_vel);
  std::memcpy(self.prev_action, s.prev_action, sizeof self.prev_action);
  self.prev_reward = s.last_reward;
  self.exists = 1;
  for (int k = 0; k < kMaxNeighbors; ++k) {
    AgentInput& a = in_.agents[1 + k];
    const NeighborFrame& n = neighbors_[k];
    if (k < s.n_neighbors && n.exists) {
      neighbor_agent(n, a);
    } else {
      std::memset(&a, 0, sizeof a);
    }
  }
  float action[kActDim] = {};
  const uint32_t c0 = hal_.cycles ? hal_.cycles(hal_.ctx) : 0;
  const uint64_t t0 = hal_.now_us(hal_.ctx);
  const int32_t err = policy_.step ? policy_.step(policy_.ctx, in_, action) : -1;
  const uint64_t t1 = hal_.now_us(hal_.ctx);
  const uint32_t c1 = hal_.cycles ? hal_.cycles(hal_.ctx) : 0;
  const uint32_t step_us = static_cast<uint32_t>(t1 - t0);
  const uint32_t step_cycles = c1 - c0;
  if (step_us > app_.worst_step_us) app_.worst_step_us = step_us;
  if (step_cycles > app_.worst_step_cycles) app_.worst_step_cycles = step_cycles;
  app_.last_step_cycles = step_cycles;
  bool finite = true;
  for (float v : action) {
    if (!(v >= -1.0f && v <= 1.0f)) finite = false;  // NaN fails both
  }
  if (err != 0 || !finite) {
    ++app_.policy_errors;
    std::memset(last_action_, 0, sizeof last_action_);
    send_setpoint(s.tick, SetpointStatus::kPolicyError, last_action_,
                  static_cast<uint16_t>(err != 0 ? err : 0xFFFF), step_us, step_cycles);
  } else {
    ++app_.decisions;
    std::memcpy(last_action_, action, sizeof last_action_);
    send_setpoint(s.tick, SetpointStatus::kOk, action, 0, step_us, step_cycles);
  }
  if (hal_.now_us(hal_.ctx) - t_in > cfg_.deadline_us) ++app_.missed_deadlines;
}

void FlightApp::on_command(const CommandFrame& c) {
  switch (c.command) {
    case Command::kResetEpisode: reset_episode(); break;
    case Command::kRequestStatus: send_status(); break;
    case Command::kShutdown:
      send_status();
      shutdown_ = true;
      log("flight app: shutdown");
      break;
  }
}

void FlightApp::send_setpoint(uint32_t tick, SetpointStatus st, const float action[kActDim], uint16_t err,
                              uint32_t step_us, uint32_t step_cycles) {
  out_.header.type = MsgType::kSetpoint;
  out_.setpoint = SetpointFrame{};
  out_.setpoint.tick = tick;
  out_.setpoint.status = st;
  out_.setpoint.policy_error = err;
  std::memcpy(out_.setpoint.action, action, sizeof out_.setpoint.action);
  out_.setpoint.step_us = step_us;
  out_.setpoint.step_cycles = step_cycles;
  send(out_);
}

void FlightApp::send_heartbeat() {
  out_.header.type = MsgType::kHeartbeat;
  out_.heartbeat = Heartbeat{};
  out_.heartbeat.time_us = hal_.now_us(hal_.ctx);
  out_.heartbeat.state = static_cast<uint8_t>(state_);
  out_.heartbeat.cycles_hz = hal_.cycles_hz;
  send(out_);
}

void FlightApp::send_status() {
  out_.header.type = MsgType::kStatus;
  out_.status = StatusFrame{};
  out_.status.uptime_us = hal_.now_us(hal_.ctx);
  out_.status.link = rx_.counters();
  out_.status.app = app_;
  send(out_);
}

void FlightApp::send(const Message& m) {
  const size_t n = tx_.encode(m, wire_, sizeof wire_);
  if (n == 0 || hal_.link_write(hal_.ctx, wire_, static_cast<uint32_t>(n)) != 0) ++app_.tx_errors;
}

}  // namespace dtppo::fw
