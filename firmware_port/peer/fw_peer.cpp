// fw_peer: the host side of the link. Spawns a firmware (fw_host, a qemu-user
// aarch64 build, or qemu-system-arm with the UART on its stdio), speaks the
// protocol to it over pipes and checks what comes back:
//   boot (a heartbeat), decisions with 0..4 neighbours whose actions must equal
//   the built-in test policy bit for bit, one frame of every rejection kind
//   (none may produce a setpoint, each must be counted in the firmware's status),
//   a hold for a missing neighbour frame, optionally the link-timeout safe
//   action, and a clean shutdown with the expected exit status.
//
// With --blob FILE the expected actions come from the runtime on that blob,
// in process (bit for bit unless --tol says otherwise, e.g. f32 across ISAs).
//
//   fw_peer [--blob FILE] [--tol X] [--ticks N] [--check-timeout-ms MS] [--icount-shift S] [--wait-s S]
//           [--expect-exit C] [--report FILE] -- COMMAND ARGS...
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "blob_file_policy.h"
#include "dtppo/formats/primitives.h"
#include "dtppo/fw/link.h"
#include "dtppo/fw/policy.h"
#include "dtppo/fw/protocol.h"
#include "dtppo/fw/runtime_policy.h"
#include "posix_hal.h"

using namespace dtppo::fw;

namespace {

struct Options {
  int ticks = 40;
  int check_timeout_ms = 0;
  int icount_shift = -1;
  double wait_s = 30;
  int expect_exit = 0;
  std::string report;
  std::string blob;
  double tol = 0;
  std::vector<char*> cmd;
};

pid_t g_child = 0;  // the firmware process, killed on failure (this is a host tool)
uint64_t g_t0 = 0;

[[noreturn]] void fail(const char* what) {
  std::fprintf(stderr, "fw_peer: FAIL: %s\n", what);
  if (g_child > 0) {
    kill(g_child, SIGKILL);
    waitpid(g_child, nullptr, 0);
  }
  std::exit(1);
}

void phase(const char* what) {
  std::fprintf(stderr, "fw_peer: %7.3f s %s\n", static_cast<double>(posix_now_us() - g_t0) / 1e6, what);
}

struct Rng {
  uint32_t s = 12345;
  float next() {
    s = s * 1664525u + 1013904223u;
    return static_cast<float>(static_cast<int32_t>(s >> 8) - (1 << 23)) / static_cast<float>(1 << 23);
  }
};

class Peer {
 public:
  Peer(int to_fw, int from_fw, double wait_s) : tx_(0xBEEF), wait_s_(wait_s) {
    link_.in_fd = from_fw;
    link_.out_fd = to_fw;
    link_.log_prefix = "fw_peer";
    hal_ = make_posix_hal(&link_);
  }

  void send(const Message& m) {
    uint8_t w[kMaxWireFrame];
    const size_t n = tx_.encode(m, w, sizeof w);
    if (n == 0) fail("encode");
    write_bytes(w, n);
    last_wire_.assign(w, w + n);
  }
  void write_bytes(const uint8_t* p, size_t n) {
    if (hal_.link_write(hal_.ctx, p, static_cast<uint32_t>(n)) != 0) fail("write to firmware");
  }
  // Sends a raw frame (header as given, CRC computed) through COBS.
  void send_raw(const Header& h, const uint8_t* payload, size_t n, bool corrupt_payload = false) {
    uint8_t raw[kMaxRawFrame + 64];
    const size_t r = raw_frame(h, payload, n, raw);
    if (corrupt_payload) raw[kHeaderSize + n / 2] ^= 0x10;
    uint8_t w[kMaxWireFrame + 64];
    const size_t k = wire_from_raw(raw, r, w, sizeof w);
    write_bytes(w, k);
  }
  Header next_header(MsgType t) {
    Header h;
    h.type = t;
    h.session = tx_.session();
    h.seq = tx_.next_seq();
    return h;
  }
  void skip_seq() {  // keeps the sender's seq moving past a crafted frame
    Message m;
    m.header.type = MsgType::kHeartbeat;
    uint8_t w[kMaxWireFrame];
    tx_.encode(m, w, sizeof w);
  }

  // Next non-heartbeat message from the firmware (records heartbeats).
  bool recv(Message& out, double wait_s, bool stop_on_heartbeat = false) {
    const uint64_t deadline = posix_now_us() + static_cast<uint64_t>(wait_s * 1e6);
    for (;;) {
      while (pos_ < len_) {
        const auto ev = rx_.push(buf_[pos_++]);
        if (ev == LinkReceiver::Event::kRejected) {
          std::fprintf(stderr, "fw_peer: rejected a frame from the firmware: %s\n",
                       reject_name(rx_.last_reject()));
          ++bad_from_fw_;
        } else if (ev == LinkReceiver::Event::kMessage) {
          const Message& m = rx_.message();
          if (m.header.type == MsgType::kHeartbeat) {
            ++heartbeats_;
            cycles_hz_ = m.heartbeat.cycles_hz;
            if (stop_on_heartbeat) {
              out = m;
              return true;
            }
            continue;
          }
          out = m;
          return true;
        }
      }
      const uint64_t now = posix_now_us();
      if (now >= deadline) return false;
      const uint64_t left = deadline - now;
      const int32_t n =
          hal_.link_read(hal_.ctx, buf_, sizeof buf_, static_cast<uint32_t>(left > 1000000 ? 1000000 : left));
      if (n < 0) return false;
      pos_ = 0;
      len_ = static_cast<size_t>(n);
    }
  }
  bool wait_heartbeat(double wait_s) {
    const uint64_t deadline = posix_now_us() + static_cast<uint64_t>(wait_s * 1e6);
    while (heartbeats_ == 0) {
      Message m;
      const uint64_t now = posix_now_us();
      if (now >= deadline) return false;
      if (!recv(m, static_cast<double>(deadline - now) / 1e6, true)) return false;
      if (m.header.type != MsgType::kHeartbeat) fail("a non-heartbeat frame before the first decision");
    }
    return true;
  }

  Hal hal_;
  PosixLink link_;
  LinkSender tx_;
  LinkReceiver rx_;
  double wait_s_;
  std::vector<uint8_t> last_wire_;
  uint8_t buf_[256];
  size_t pos_ = 0, len_ = 0;
  uint32_t heartbeats_ = 0;
  uint32_t cycles_hz_ = 0;
  uint32_t bad_from_fw_ = 0;
};

struct Tick {
  SensorFrame s;
  NeighborFrame nb[kMaxNeighbors];
};

Tick make_tick(Rng& rng, uint32_t tick, int n_nb, bool start) {
  Tick t;
  t.s.tick = tick;
  t.s.n_neighbors = static_cast<uint8_t>(n_nb);
  t.s.flags = start ? kSensorEpisodeStart : 0;
  for (float& v : t.s.obs) v = rng.next();
  t.s.last_reward = start ? 0.0f : rng.next();
  for (float& v : t.s.prev_action) v = start ? 0.0f : rng.next();
  for (int k = 0; k < n_nb; ++k) {
    NeighborFrame& n = t.nb[k];
    n.tick = tick;
    n.slot = static_cast<uint8_t>(k);
    n.flags = t.s.flags;
    n.exists = (k == 2 && tick % 3 == 0) ? 0 : 1;  // some padding slots too
    if (!n.exists) continue;
    for (float& v : n.obs) v = rng.next();
    for (float& v : n.rel_pos) v = 3.0f * rng.next();
    for (float& v : n.rel_vel) v = rng.next();
    for (float& v : n.prev_action) v = rng.next();
    n.prev_reward = rng.next();
  }
  return t;
}

// The policy the firmware should be running, stepped in process.
struct Reference {
  TestPolicyState test;
  BlobFilePolicy blob;
  Policy policy;
  explicit Reference(const std::string& path) {
    policy = make_test_policy(&test);
    if (path.empty()) return;
    const int rc = blob.open(path);
    if (rc == BlobFilePolicy::kUnreadable) fail("cannot open --blob");
    if (rc != 0) fail((std::string("--blob: ") + dtppo_rt_strerror(rc)).c_str());
    policy = blob.rt.policy();
  }
  void reset() { policy.reset(policy.ctx); }
};

void expected_action(const Tick& t, Reference& ref, float out[kActDim]) {
  DecisionInput in{};
  in.tick = t.s.tick;
  AgentInput& self = in.agents[0];
  std::memcpy(self.obs, t.s.obs, sizeof self.obs);
  std::memcpy(self.prev_action, t.s.prev_action, sizeof self.prev_action);
  self.prev_reward = t.s.last_reward;
  self.exists = 1;
  for (int k = 0; k < t.s.n_neighbors; ++k) {
    const NeighborFrame& n = t.nb[k];
    if (!n.exists) continue;
    neighbor_agent(n, in.agents[1 + k]);
  }
  if (ref.policy.step(ref.policy.ctx, in, out) != 0) fail("reference policy step failed");
}

void send_tick(Peer& p, const Tick& t, int n_send) {
  Message m;
  for (int k = 0; k < n_send; ++k) {
    m.header.type = MsgType::kNeighbor;
    m.neighbor = t.nb[k];
    p.send(m);
  }
  m.header.type = MsgType::kSensor;
  m.sensor = t.s;
  p.send(m);
}

SetpointFrame expect_setpoint(Peer& p, uint32_t tick, SetpointStatus st, const char* what) {
  Message m;
  if (!p.recv(m, p.wait_s_)) fail(what);
  if (m.header.type != MsgType::kSetpoint) {
    std::fprintf(stderr, "fw_peer: got type %d\n", static_cast<int>(m.header.type));
    fail(what);
  }
  if (m.setpoint.tick != tick || m.setpoint.status != st) {
    std::fprintf(stderr, "fw_peer: setpoint tick %u status %d, want tick %u status %d\n", m.setpoint.tick,
                 static_cast<int>(m.setpoint.status), tick, static_cast<int>(st));
    fail(what);
  }
  return m.setpoint;
}

bool same_bits(const float* a, const float* b) {
  return std::memcmp(a, b, kActDim * sizeof(float)) == 0;
}

double g_tol = 0;
double g_max_diff = 0;
bool close_enough(const float* a, const float* b) {
  if (g_tol == 0) return same_bits(a, b);
  for (int j = 0; j < kActDim; ++j) {
    const double d = std::fabs(static_cast<double>(a[j]) - static_cast<double>(b[j]));
    if (d > g_max_diff) g_max_diff = d;
    if (!(d <= g_tol)) return false;
  }
  return true;
}

struct CycleStats {
  uint64_t sum = 0;
  uint32_t min = 0xFFFFFFFFu, max = 0, n = 0;
  void add(uint32_t c) {
    sum += c;
    if (c < min) min = c;
    if (c > max) max = c;
    ++n;
  }
};

int run(const Options& o) {
  int to_fw[2], from_fw[2];
  if (pipe(to_fw) != 0 || pipe(from_fw) != 0) fail("pipe");
  const pid_t pid = fork();
  if (pid < 0) fail("fork");
  if (pid == 0) {
    dup2(to_fw[0], 0);
    dup2(from_fw[1], 1);
    close(to_fw[0]);
    close(to_fw[1]);
    close(from_fw[0]);
    close(from_fw[1]);
    execvp(o.cmd[0], o.cmd.data());
    std::perror("fw_peer: exec");
    _exit(127);
  }
  g_child = pid;
  close(to_fw[0]);
  close(from_fw[1]);
  signal(SIGPIPE, SIG_IGN);
  Peer p(to_fw[1], from_fw[0], o.wait_s);
  const uint64_t t_start = posix_now_us();
  g_t0 = t_start;

  if (!p.wait_heartbeat(o.wait_s)) fail("no heartbeat from the firmware (did it boot?)");
  std::fprintf(stderr, "fw_peer: firmware up (first heartbeat after %.3f s, cycles_hz %u)\n",
               static_cast<double>(posix_now_us() - t_start) / 1e6, p.cycles_hz_);

  Rng rng;
  Reference ref(o.blob);
  g_tol = o.tol;
  uint32_t tick = 0;
  uint32_t want_decisions = 0, want_holds = 0;
  CycleStats cycles;
  float last_action[kActDim] = {};
  auto decide = [&](const Tick& t, const char* what) {
    float want[kActDim];
    if (t.s.flags & kSensorEpisodeStart) ref.reset();
    expected_action(t, ref, want);
    send_tick(p, t, t.s.n_neighbors);
    const SetpointFrame sp = expect_setpoint(p, t.s.tick, SetpointStatus::kOk, what);
    if (!close_enough(sp.action, want)) {
      std::fprintf(stderr, "fw_peer: tick %u action %.9g %.9g %.9g %.9g, want %.9g %.9g %.9g %.9g\n",
                   t.s.tick, sp.action[0], sp.action[1], sp.action[2], sp.action[3], want[0], want[1],
                   want[2], want[3]);
      fail("action differs from the reference policy");
    }
    std::memcpy(last_action, sp.action, sizeof last_action);
    cycles.add(sp.step_cycles);
    ++want_decisions;
  };

  // 1) Decisions with 0..4 neighbours.
  for (int i = 0; i < o.ticks; ++i, ++tick) {
    decide(make_tick(rng, tick, i % 5, i == 0), "decision");
  }

  phase("decisions done");
  // 2) One frame of every rejection kind; none may be answered.
  uint32_t want_rej[static_cast<int>(Reject::kCount)] = {};
  auto want = [&](Reject r) { ++want_rej[static_cast<int>(r)]; };
  {
    Tick t = make_tick(rng, tick, 0, false);
    Message m;
    m.header.type = MsgType::kSensor;
    m.sensor = t.s;
    uint8_t pl[kMaxPayload + 64];
    const size_t n = encode_payload(m, pl);

    p.send_raw(p.next_header(MsgType::kSensor), pl, n, /*corrupt_payload=*/true);  // bit error
    p.skip_seq();
    want(Reject::kCrc);

    Header h = p.next_header(MsgType::kSensor);  // cut short: fewer bytes than header + CRC
    uint8_t raw[kMaxRawFrame];
    raw_frame(h, pl, n, raw);
    uint8_t w[kMaxWireFrame];
    size_t k = wire_from_raw(raw, 10, w, sizeof w);
    p.write_bytes(w, k);
    want(Reject::kTruncated);

    h.payload_len = static_cast<uint16_t>(n);  // payload shorter than its header says
    p.send_raw(h, pl, n - 8);
    want(Reject::kTruncated);
    p.skip_seq();

    std::vector<uint8_t> big(700, 0x55);  // no delimiter for 700 bytes
    big.push_back(0);
    p.write_bytes(big.data(), big.size());
    want(Reject::kOversized);

    h = p.next_header(MsgType::kSensor);  // payload_len over the maximum
    h.payload_len = static_cast<uint16_t>(kMaxPayload + 1);
    p.send_raw(h, pl, n);
    want(Reject::kOversized);
    p.skip_seq();

    const uint8_t garbage[] = {0x05, 0x11, 0x22, 0x00};  // a code byte past the end
    p.write_bytes(garbage, sizeof garbage);
    want(Reject::kCobs);

    h = p.next_header(MsgType::kSensor);
    h.version = 2;
    h.payload_len = static_cast<uint16_t>(n);
    p.send_raw(h, pl, n);
    want(Reject::kVersion);
    p.skip_seq();

    h = p.next_header(static_cast<MsgType>(0x7E));
    h.payload_len = static_cast<uint16_t>(n);
    p.send_raw(h, pl, n);
    want(Reject::kType);
    p.skip_seq();

    h = p.next_header(MsgType::kCommand);  // a sensor payload in a command frame
    h.payload_len = static_cast<uint16_t>(n);
    p.send_raw(h, pl, n);
    want(Reject::kPayloadSize);
    p.skip_seq();

    m.sensor.obs[7] = std::nanf("");
    p.send(m);
    want(Reject::kBadValue);
    m.sensor.obs[7] = 0.5f;

    m.header.type = MsgType::kSetpoint;  // the firmware sends setpoints, it does not take them
    m.setpoint = SetpointFrame{};
    p.send(m);
    want(Reject::kUnexpected);

    m.header.type = MsgType::kSensor;  // a tick not newer than the last decided one
    m.sensor = t.s;
    m.sensor.tick = tick - 1;
    p.send(m);
    want(Reject::kStale);

    h = p.next_header(MsgType::kSensor);  // older seq than the last accepted frame
    h.seq -= 3;
    h.payload_len = static_cast<uint16_t>(n);
    p.send_raw(h, pl, n);
    want(Reject::kOutOfOrder);

    // A valid decision, then the very same bytes again (a duplicated frame).
    decide(t, "decision after the rejection cases");
    std::vector<uint8_t> dup = p.last_wire_;
    p.write_bytes(dup.data(), dup.size());
    want(Reject::kDuplicate);
    ++tick;
  }

  phase("rejection cases done");
  // 3) The link still works; a missing neighbour frame gives a hold, not a decision.
  decide(make_tick(rng, tick++, 3, false), "decision after the duplicate");
  {
    Tick t = make_tick(rng, tick++, 2, false);
    send_tick(p, t, 1);  // slot 1 never sent
    const SetpointFrame sp = expect_setpoint(p, t.s.tick, SetpointStatus::kHold, "hold");
    if (!same_bits(sp.action, last_action)) fail("a hold must repeat the last action");
    ++want_holds;
  }
  decide(make_tick(rng, tick++, 4, false), "decision after the hold");

  // 4) Link timeout: silence, then the safe action; then a fresh episode state.
  if (o.check_timeout_ms > 0) {
    usleep(static_cast<useconds_t>(o.check_timeout_ms) * 1000u);
    const SetpointFrame sp = expect_setpoint(p, tick - 1, SetpointStatus::kSafeTimeout, "safe action");
    const float zero[kActDim] = {};
    if (!same_bits(sp.action, zero)) fail("the safe action must be zero velocity");
    // Drain further safe setpoints that arrived during the silence, then resume.
    ref.reset();
    Tick t = make_tick(rng, tick++, 1, false);
    float want_a[kActDim];
    expected_action(t, ref, want_a);
    send_tick(p, t, 1);
    for (;;) {
      Message m;
      if (!p.recv(m, p.wait_s_)) fail("no setpoint after the link came back");
      if (m.header.type == MsgType::kSetpoint && m.setpoint.status == SetpointStatus::kSafeTimeout) continue;
      if (m.header.type != MsgType::kSetpoint || m.setpoint.status != SetpointStatus::kOk ||
          m.setpoint.tick != t.s.tick || !close_enough(m.setpoint.action, want_a))
        fail("decision after the link came back (policy state must restart)");
      break;
    }
    ++want_decisions;
  }

  phase("hold and timeout done");
  // 5) Status, then shutdown.
  Message m;
  m.header.type = MsgType::kCommand;
  m.command = CommandFrame{};
  m.command.command = Command::kShutdown;
  p.send(m);
  Message st;
  if (!p.recv(st, p.wait_s_) || st.header.type != MsgType::kStatus) fail("no status frame at shutdown");
  const LinkCounters& lc = st.status.link;
  const AppCounters& ac = st.status.app;
  bool ok = true;
  for (int r = 0; r < static_cast<int>(Reject::kCount); ++r) {
    if (lc.rejected[r] != want_rej[r]) {
      std::fprintf(stderr, "fw_peer: firmware counted %u '%s' rejections, want %u\n", lc.rejected[r],
                   reject_name(static_cast<Reject>(r)), want_rej[r]);
      ok = false;
    }
  }
  if (ac.decisions != want_decisions || ac.holds != want_holds) {
    std::fprintf(stderr, "fw_peer: decisions %u holds %u, want %u %u\n", ac.decisions, ac.holds,
                 want_decisions, want_holds);
    ok = false;
  }
  if (o.check_timeout_ms > 0 && ac.link_timeouts != 1) {
    std::fprintf(stderr, "fw_peer: link_timeouts %u, want 1\n", ac.link_timeouts);
    ok = false;
  }
  if (p.bad_from_fw_ != 0) ok = false;
  if (!ok) fail("counters");

  phase("status checked");
  int status = 0;
  const uint64_t deadline = posix_now_us() + static_cast<uint64_t>(o.wait_s * 1e6);
  pid_t w = 0;
  while ((w = waitpid(pid, &status, WNOHANG)) == 0 && posix_now_us() < deadline) usleep(10000);
  if (w == 0) fail("the firmware did not exit after shutdown");
  g_child = 0;
  const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  if (code != o.expect_exit) {
    std::fprintf(stderr, "fw_peer: exit status %d, want %d\n", code, o.expect_exit);
    fail("exit status");
  }

  const double mean = cycles.n ? static_cast<double>(cycles.sum) / cycles.n : 0.0;
  char line[512];
  std::snprintf(
      line, sizeof line,
      "{\"decisions\": %u, \"holds\": %u, \"rejected\": %u, \"lost\": %u, \"missed_deadlines\": %u, "
      "\"worst_step_us\": %u, \"cycles_hz\": %u, \"step_cycles_min\": %u, \"step_cycles_mean\": %.1f, "
      "\"step_cycles_max\": %u, \"instructions_per_decision\": %.0f, \"max_abs_action_diff\": %.3g}",
      ac.decisions, ac.holds, lc.rejected_total(), lc.lost, ac.missed_deadlines, ac.worst_step_us,
      p.cycles_hz_, cycles.n ? cycles.min : 0, mean, cycles.max,
      (o.icount_shift >= 0 && p.cycles_hz_ > 0)
          ? mean * 1e9 / (static_cast<double>(p.cycles_hz_) * std::ldexp(1.0, o.icount_shift))
          : -1.0,
      g_max_diff);
  std::printf("%s\n", line);
  if (!o.report.empty()) {
    FILE* f = std::fopen(o.report.c_str(), "w");
    if (f) {
      std::fprintf(f, "%s\n", line);
      std::fclose(f);
    }
  }
  std::fprintf(stderr, "fw_peer: PASS in %.2f s\n", static_cast<double>(posix_now_us() - t_start) / 1e6);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  int i = 1;
  for (; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> const char* {
      if (i + 1 >= argc) fail("missing option value");
      return argv[++i];
    };
    if (a == "--") {
      ++i;
      break;
    } else if (a == "--ticks") {
      o.ticks = std::atoi(next());
    } else if (a == "--check-timeout-ms") {
      o.check_timeout_ms = std::atoi(next());
    } else if (a == "--icount-shift") {
      o.icount_shift = std::atoi(next());
    } else if (a == "--wait-s") {
      o.wait_s = std::atof(next());
    } else if (a == "--expect-exit") {
      o.expect_exit = std::atoi(next());
    } else if (a == "--blob") {
      o.blob = next();
    } else if (a == "--tol") {
      o.tol = std::atof(next());
    } else if (a == "--report") {
      o.report = next();
    } else {
      std::fprintf(stderr, "usage: fw_peer [options] -- COMMAND ARGS...\n");
      return 2;
    }
  }
  for (; i < argc; ++i) o.cmd.push_back(argv[i]);
  if (o.cmd.empty()) {
    std::fprintf(stderr, "fw_peer: no firmware command\n");
    return 2;
  }
  o.cmd.push_back(nullptr);
  return run(o);
}
