// The bare-metal firmware: board bring-up, then the flight app on the UART
// until a shutdown command; fw_main's status becomes qemu's exit status
// (startup.cpp, semihosting). The board, policy and app live in fw_main's frame:
// no global mutable state.
#include "board.h"
#include "dtppo/fw/flight_app.h"
#include "dtppo/fw/policy.h"

extern "C" int fw_main() {
  dtppo::fw::cm::Board board;
  const dtppo::fw::Hal hal = dtppo::fw::cm::board_init(&board);
  hal.log(hal.ctx, "boot");
  dtppo::fw::TestPolicyState policy_state;
  const dtppo::fw::Policy policy = dtppo::fw::make_test_policy(&policy_state);
  dtppo::fw::AppConfig cfg;
  cfg.link_timeout_us = 1000000;  // qemu time runs with the host's pace: be lenient
  cfg.heartbeat_period_us = 200000;
  dtppo::fw::FlightApp app(hal, policy, cfg);
  const int status = app.run();
  hal.log(hal.ctx, status == 0 ? "exit 0" : "exit nonzero");
  return status;
}
