// The flight app: sensor + neighbour frames in, policy step, setpoint out,
// with deadline accounting, counters, heartbeats and the link-timeout safe
// action. Target-independent: everything it touches comes through Hal.
#pragma once

#include <cstdint>

#include "dtppo/fw/hal.h"
#include "dtppo/fw/link.h"
#include "dtppo/fw/policy.h"
#include "dtppo/fw/protocol.h"

namespace dtppo::fw {

struct AppConfig {
  // No valid sensor frame for this long (after the first one): safe state,
  // safe setpoints (zero velocity) every heartbeat period until sensor frames return.
  uint32_t link_timeout_us = 250000;
  // Sensor frame processed -> setpoint written; 1/48 s, the sim's decision rate.
  uint32_t deadline_us = 20833;
  uint32_t heartbeat_period_us = 200000;
  uint16_t session = 1;  // link session of the firmware's outgoing frames
};

class FlightApp {
 public:
  FlightApp(const Hal& hal, const Policy& policy, const AppConfig& cfg);

  // One pass: waits up to `wait_us` for link bytes, handles every complete
  // frame, then the timers (heartbeat, link timeout). Returns false when the
  // app should stop (shutdown command, or the link closed).
  bool poll(uint32_t wait_us);
  // Polls until stop. Returns 0 after a shutdown command, 2 when the link closed.
  int run();

  FwState state() const { return state_; }
  const AppCounters& counters() const { return app_; }
  const LinkCounters& link_counters() const { return rx_.counters(); }
  const float* last_action() const { return last_action_; }
  bool shutdown_requested() const { return shutdown_; }

 private:
  void on_message(const Message& m);
  void on_sensor(const SensorFrame& s);
  void on_neighbor(const NeighborFrame& n);
  void on_command(const CommandFrame& c);
  void decide(const SensorFrame& s, uint64_t t_in);
  void send_setpoint(uint32_t tick, SetpointStatus st, const float action[kActDim], uint16_t err,
                     uint32_t step_us, uint32_t step_cycles);
  void send_heartbeat();
  void send_status();
  void send(const Message& m);
  void timers();
  void reset_episode();
  void log(const char* line);

  Hal hal_;
  Policy policy_;
  AppConfig cfg_;
  LinkReceiver rx_;
  LinkSender tx_;
  FwState state_ = FwState::kBoot;
  AppCounters app_;
  bool shutdown_ = false;
  bool closed_ = false;

  uint64_t last_sensor_us_ = 0;
  uint64_t next_heartbeat_us_ = 0;
  uint64_t next_safe_us_ = 0;
  bool have_last_tick_ = false;
  uint32_t last_tick_ = 0;
  uint32_t pending_tick_ = 0;
  uint8_t have_mask_ = 0;  // neighbour slots received for pending_tick_
  NeighborFrame neighbors_[kMaxNeighbors];
  float last_action_[kActDim] = {};
  DecisionInput in_{};
  Message out_;
  uint8_t wire_[kMaxWireFrame] = {};
};

}  // namespace dtppo::fw
