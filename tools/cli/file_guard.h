// What the CLI does so that no command loses a user's work: a run directory has one writer at a time
// (RunLock), a fresh run never lands in a directory that already holds something, and no command writes
// an output over one of its own inputs.
#pragma once

#include <string>
#include <vector>

namespace dtppo::cli {

// An exclusive flock(2) on <dir>/.lock held for the object's lifetime. The kernel drops it when the
// process ends in any way (exit, crash, SIGKILL), so a dead run never leaves the directory locked; the
// file itself stays and holds the pid of the last holder (for the error message only).
class RunLock {
 public:
  // Throws UsageError naming the directory (and the holder's pid) when another process holds it.
  explicit RunLock(const std::string& dir);
  ~RunLock();
  RunLock(const RunLock&) = delete;
  RunLock& operator=(const RunLock&) = delete;

 private:
  int fd_ = -1;
};

// The entries of `dir` other than the lock file and temporaries of dead writers (empty when it does
// not exist).
std::vector<std::string> run_dir_entries(const std::string& dir);

// The files (and the replay/ directory of MADDPG's and MARDPG's replay segments) `dtppo train` writes into a
// run directory; `--overwrite` removes exactly these.
const std::vector<std::string>& run_files();

// Throws UsageError("<option>: <out> is also an input ...") when `out` names the same file as one of
// `inputs` (same inode, or the same path once made absolute), or names a directory.
void refuse_overwriting_input(const std::string& option, const std::string& out,
                              const std::vector<std::string>& inputs);

}  // namespace dtppo::cli
