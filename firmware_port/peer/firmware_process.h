// Host side of the link for tools (dtppo hil): one firmware instance as a
// child process (fw_host, qemu-user, qemu-system-arm with the UART on stdio),
// reached over pipes with the link protocol. Host-only: heap, exceptions.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <string>
#include <vector>

#include "dtppo/fw/link.h"
#include "dtppo/fw/protocol.h"

namespace dtppo::fw {

class FirmwareProcess {
 public:
  // Spawns argv (stderr inherited). Throws std::runtime_error when it cannot.
  FirmwareProcess(const std::vector<std::string>& argv, uint16_t session);
  ~FirmwareProcess();
  FirmwareProcess(const FirmwareProcess&) = delete;
  FirmwareProcess& operator=(const FirmwareProcess&) = delete;

  // The wire bytes of `m` (advances the sequence number; the caller may drop or damage them).
  std::vector<uint8_t> encode(const Message& m);
  // Writes bytes to the firmware; false when it is gone.
  bool write(const std::vector<uint8_t>& bytes);
  bool send(const Message& m) { return write(encode(m)); }
  // The next message other than a heartbeat, waiting up to `timeout_s`; false on timeout or a closed link.
  bool recv(Message& out, double timeout_s);
  // Waits for the first heartbeat (boot).
  bool wait_heartbeat(double timeout_s);
  // Sends shutdown and returns the status frame's counters (false if none came).
  bool shutdown(StatusFrame& status, double timeout_s);
  // Exit code after shutdown (waits up to timeout_s), -1 if it did not exit; kills it then.
  int wait_exit(double timeout_s);
  void kill_now();
  bool alive() const { return pid_ > 0; }
  uint32_t cycles_hz() const { return cycles_hz_; }
  const LinkCounters& rx_counters() const { return rx_.counters(); }

 private:
  bool next(Message& out, double timeout_s, bool heartbeats);

  pid_t pid_ = -1;
  int to_ = -1, from_ = -1;
  LinkSender tx_;
  LinkReceiver rx_;
  uint8_t buf_[512] = {};
  size_t pos_ = 0, len_ = 0;
  uint32_t heartbeats_ = 0, cycles_hz_ = 0;
};

}  // namespace dtppo::fw
