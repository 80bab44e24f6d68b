#include "firmware_process.h"

#include <errno.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <stdexcept>

namespace dtppo::fw {
namespace {

double now_s() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

}  // namespace

FirmwareProcess::FirmwareProcess(const std::vector<std::string>& argv, uint16_t session) : tx_(session) {
  if (argv.empty()) throw std::runtime_error("firmware: empty command");
  int in[2], out[2];
  if (pipe(in) != 0) throw std::runtime_error("firmware: pipe failed");
  if (pipe(out) != 0) {
    close(in[0]);
    close(in[1]);
    throw std::runtime_error("firmware: pipe failed");
  }
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  signal(SIGPIPE, SIG_IGN);
  pid_ = fork();
  if (pid_ < 0) throw std::runtime_error("firmware: fork failed");
  if (pid_ == 0) {
    dup2(in[0], 0);
    dup2(out[1], 1);
    close(in[0]);
    close(in[1]);
    close(out[0]);
    close(out[1]);
    execvp(args[0], args.data());
    _exit(127);
  }
  close(in[0]);
  close(out[1]);
  to_ = in[1];
  from_ = out[0];
}

FirmwareProcess::~FirmwareProcess() {
  kill_now();
  if (to_ >= 0) close(to_);
  if (from_ >= 0) close(from_);
}

void FirmwareProcess::kill_now() {
  if (pid_ <= 0) return;
  kill(pid_, SIGKILL);
  waitpid(pid_, nullptr, 0);
  pid_ = -1;
}

std::vector<uint8_t> FirmwareProcess::encode(const Message& m) {
  std::vector<uint8_t> w(kMaxWireFrame);
  w.resize(tx_.encode(m, w.data(), w.size()));
  return w;
}

bool FirmwareProcess::write(const std::vector<uint8_t>& bytes) {
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(to_, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += static_cast<size_t>(n);
  }
  return true;
}

bool FirmwareProcess::next(Message& out, double timeout_s, bool heartbeats) {
  const double deadline = now_s() + timeout_s;
  for (;;) {
    while (pos_ < len_) {
      if (rx_.push(buf_[pos_++]) != LinkReceiver::Event::kMessage) continue;
      const Message& m = rx_.message();
      if (m.header.type == MsgType::kHeartbeat) {
        ++heartbeats_;
        cycles_hz_ = m.heartbeat.cycles_hz;
        if (!heartbeats) continue;
      }
      out = m;
      return true;
    }
    const double left = deadline - now_s();
    if (left <= 0) return false;
    pollfd p{from_, POLLIN, 0};
    const int r = ::poll(&p, 1, static_cast<int>(left * 1000) + 1);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) return false;
    const ssize_t n = ::read(from_, buf_, sizeof buf_);
    if (n <= 0) return false;
    pos_ = 0;
    len_ = static_cast<size_t>(n);
  }
}

bool FirmwareProcess::recv(Message& out, double timeout_s) {
  return next(out, timeout_s, false);
}

bool FirmwareProcess::wait_heartbeat(double timeout_s) {
  const double deadline = now_s() + timeout_s;
  Message m;
  while (heartbeats_ == 0) {
    const double left = deadline - now_s();
    if (left <= 0 || !next(m, left, true)) return false;
  }
  return true;
}

bool FirmwareProcess::shutdown(StatusFrame& status, double timeout_s) {
  Message m;
  m.header.type = MsgType::kCommand;
  m.command = CommandFrame{};
  m.command.command = Command::kShutdown;
  if (!send(m)) return false;
  const double deadline = now_s() + timeout_s;
  for (;;) {
    const double left = deadline - now_s();
    if (left <= 0 || !recv(m, left)) return false;
    if (m.header.type == MsgType::kStatus) {
      status = m.status;
      return true;
    }
  }
}

int FirmwareProcess::wait_exit(double timeout_s) {
  if (pid_ <= 0) return -1;
  const double deadline = now_s() + timeout_s;
  int st = 0;
  for (;;) {
    const pid_t w = waitpid(pid_, &st, WNOHANG);
    if (w == pid_) {
      pid_ = -1;
      return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
    }
    if (now_s() > deadline) {
      kill_now();
      return -1;
    }
    usleep(5000);
  }
}

}  // namespace dtppo::fw
