// fw_host: the flight app as a POSIX process. The link is stdin (peer ->
// firmware) and stdout (firmware -> peer); logs go to stderr. The same source
// is the aarch64 Linux companion-computer build.
//
//   fw_host [--link-timeout-us N] [--deadline-us N] [--heartbeat-us N] [--session N]
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "dtppo/fw/flight_app.h"
#include "dtppo/fw/policy.h"
#include "posix_hal.h"

namespace {

bool parse_u32(const char* s, uint32_t* out) {
  char* end = nullptr;
  const unsigned long v = std::strtoul(s, &end, 10);
  if (end == s || *end != '\0' || v > 0xFFFFFFFFul) return false;
  *out = static_cast<uint32_t>(v);
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  dtppo::fw::AppConfig cfg;
  for (int i = 1; i < argc; ++i) {
    uint32_t v = 0;
    const bool has_value = i + 1 < argc && parse_u32(argv[i + 1], &v);
    if (std::strcmp(argv[i], "--link-timeout-us") == 0 && has_value) {
      cfg.link_timeout_us = v;
    } else if (std::strcmp(argv[i], "--deadline-us") == 0 && has_value) {
      cfg.deadline_us = v;
    } else if (std::strcmp(argv[i], "--heartbeat-us") == 0 && has_value && v > 0) {
      cfg.heartbeat_period_us = v;
    } else if (std::strcmp(argv[i], "--session") == 0 && has_value && v <= 0xFFFF) {
      cfg.session = static_cast<uint16_t>(v);
    } else {
      std::fprintf(stderr,
                   "usage: fw_host [--link-timeout-us N] [--deadline-us N] [--heartbeat-us N] "
                   "[--session N]\n");
      return 2;
    }
    ++i;
  }
  dtppo::fw::PosixLink link;
  const dtppo::fw::Hal hal = dtppo::fw::make_posix_hal(&link);
  dtppo::fw::TestPolicyState policy_state;
  const dtppo::fw::Policy policy = dtppo::fw::make_test_policy(&policy_state);
  dtppo::fw::FlightApp app(hal, policy, cfg);
  return app.run();
}
