#include "file_guard.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <string>

#include "command.h"
#include "dtppo/formats/host/atomic_file.h"

namespace dtppo::cli {

namespace fs = std::filesystem;

RunLock::RunLock(const std::string& dir) {
  const std::string path = dir + "/.lock";
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw UsageError("run.dir " + dir + ": cannot create its lock file: " + std::strerror(errno));
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    char buf[32] = {};
    const ssize_t n = ::pread(fd_, buf, sizeof buf - 1, 0);
    ::close(fd_);
    fd_ = -1;
    std::string holder = n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : std::string("?");
    while (!holder.empty() && (holder.back() == '\n' || holder.back() == ' ')) holder.pop_back();
    throw UsageError("run.dir " + dir + " is in use by another dtppo process (pid " + holder +
                     "); one writer per run directory");
  }
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd_, 0) == 0 && ::pwrite(fd_, pid.data(), pid.size(), 0) < 0) {
    // The pid is only for the message of a second writer; the lock itself holds.
  }
}

RunLock::~RunLock() {
  if (fd_ >= 0) ::close(fd_);  // closing the descriptor releases the flock
}

std::vector<std::string> run_dir_entries(const std::string& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return out;
  formats::remove_stale_temps(dir);
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (name != ".lock") out.push_back(name);
  }
  return out;
}

const std::vector<std::string>& run_files() {
  static const std::vector<std::string> kFiles = {
      "checkpoint.safetensors", "config.yaml", "metrics.csv", "metrics.jsonl", "resume.log", "curves.png",
      // the MADDPG trainer's companion files (trainer/ddpg/ddpg_trainer.h)
      "maddpg_state.0.safetensors", "maddpg_state.1.safetensors", "replay"};
  return kFiles;
}

void refuse_overwriting_input(const std::string& option, const std::string& out,
                              const std::vector<std::string>& inputs) {
  if (out.empty()) return;
  std::error_code ec;
  if (fs::is_directory(out, ec)) throw UsageError(option + ": " + out + " is a directory, not a file");
  const fs::path out_abs = fs::weakly_canonical(fs::absolute(out), ec);
  for (const auto& in : inputs) {
    if (in.empty()) continue;
    std::error_code e1;
    const bool same_inode = fs::exists(out, e1) && fs::exists(in, e1) && fs::equivalent(out, in, e1);
    std::error_code e2;
    const bool same_path = fs::weakly_canonical(fs::absolute(in), e2) == out_abs;
    if (same_inode || same_path)
      throw UsageError(option + ": " + out + " is also an input (" + in +
                       "); refusing to write over it, choose another output file");
  }
}

}  // namespace dtppo::cli
