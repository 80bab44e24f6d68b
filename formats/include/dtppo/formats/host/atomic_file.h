// Atomic file writes for the host tools (checkpoints, blobs, calibration files): the bytes go to
// `<path>.tmp.<pid>` next to the target, are fsynced and renamed over it, and the directory is fsynced,
// so a crash never leaves a half-written file in place. A writer killed between open and rename leaves
// its temporary behind; the next writer of any file in the same directory removes the temporaries whose
// writer process no longer exists (`remove_stale_temps`). Host only (POSIX, exceptions).
#pragma once

#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/types.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>

namespace dtppo::formats {

// The directory part of `path` ("." for a bare name).
inline std::string parent_dir(const std::string& path) {
  const auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

// Whether `name` is a temporary of an atomic write ("<anything>.tmp.<pid>") and, if so, its pid.
inline bool temp_writer_pid(const std::string& name, long* pid) {
  const auto k = name.rfind(".tmp.");
  if (k == std::string::npos || k + 5 >= name.size()) return false;
  char* end = nullptr;
  const long p = std::strtol(name.c_str() + k + 5, &end, 10);
  if (end == nullptr || *end != '\0' || p <= 0) return false;
  *pid = p;
  return true;
}

// Removes the temporaries of dead writers in `dir` (a live writer's file is kept: kill(pid, 0) succeeds
// or fails with EPERM for a live process). Returns how many were removed; never throws.
inline int remove_stale_temps(const std::string& dir) {
  DIR* d = ::opendir(dir.c_str());
  if (d == nullptr) return 0;
  int removed = 0;
  while (const dirent* e = ::readdir(d)) {
    long pid = 0;
    if (!temp_writer_pid(e->d_name, &pid)) continue;
    if (pid == static_cast<long>(::getpid())) continue;  // our own (a write in progress elsewhere)
    if (::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) continue;
    if (::unlink((dir + "/" + e->d_name).c_str()) == 0) ++removed;
  }
  ::closedir(d);
  return removed;
}

// Writes `bytes` to `path` atomically (see above). Throws std::runtime_error naming the path.
inline void write_file_atomic(const std::string& path, const std::uint8_t* bytes, std::size_t size) {
  const std::string dir = parent_dir(path);
  remove_stale_temps(dir);
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) throw std::runtime_error(path + ": cannot create " + tmp + ": " + std::strerror(errno));
  std::size_t done = 0;
  while (done < size) {
    const ssize_t w = ::write(fd, bytes + done, size - done);
    if (w <= 0) {
      const std::string err = w < 0 ? std::strerror(errno) : "no progress";
      ::close(fd);
      ::unlink(tmp.c_str());
      throw std::runtime_error(path + ": write failed: " + err);
    }
    done += static_cast<std::size_t>(w);
  }
  if (::fsync(fd) != 0) {
    const std::string err = std::strerror(errno);
    ::close(fd);
    ::unlink(tmp.c_str());
    throw std::runtime_error(path + ": fsync failed: " + err);
  }
  if (::close(fd) != 0) {
    ::unlink(tmp.c_str());
    throw std::runtime_error(path + ": close failed");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string err = std::strerror(errno);
    ::unlink(tmp.c_str());
    throw std::runtime_error(path + ": rename failed: " + err);
  }
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);  // make the rename itself durable
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

}  // namespace dtppo::formats
