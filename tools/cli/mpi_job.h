// This process's place in an MPI job (`mpiexec -n N dtppo train`, docs/DISTRIBUTED.md). Launchers say
// they started a job through the environment (Open MPI: OMPI_COMM_WORLD_SIZE/RANK; MPICH, Intel MPI and
// Slurm's PMI: PMI_SIZE/RANK); a process started without one is a job of one and never touches MPI.
// The CLI owns MPI: this starts and finalises it, and ends the whole job when one rank fails alone.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "ppo/collective.h"

namespace dtppo::cli {

struct LaunchInfo {
  int size = 1, rank = 0;  // what the launcher announced (1, 0 without one)
};
LaunchInfo launch_from_environment();

// Ends a job whose ranks agreed it fails: every rank returns `code`; the one that says why has said it.
struct AgreedFailure {
  int code;
};

class MpiJob {
 public:
  // A job of one without a launcher; otherwise initialises MPI. Throws UsageError (rank 0 of the
  // launcher's count prints it, see print_on_this_rank) when launched as one of N > 1 processes by a
  // dtppo built without MPI.
  MpiJob();
  ~MpiJob();
  MpiJob(const MpiJob&) = delete;
  MpiJob& operator=(const MpiJob&) = delete;

  static bool built_with_mpi();
  int rank() const { return rank_; }
  int size() const { return size_; }
  bool distributed() const { return size_ > 1; }
  bool lead() const { return rank_ == 0; }           // rank 0 alone writes files and prints progress
  ppo::Collective* peers() { return peers_.get(); }  // null for a job of one

  // Each rank's exit code of a step (0: ok) -> the worst code and the lowest rank that has it.
  struct Verdict {
    int code = 0, rank = -1;
  };
  Verdict agree(int code);
  // Every rank's value, by rank.
  std::vector<std::uint64_t> gather(std::uint64_t value);
  // Ends every rank of the job with `code` (MPI_Abort); returns only in a job of one.
  void abort(int code);

 private:
  int rank_ = 0, size_ = 1;
  std::unique_ptr<ppo::Collective> peers_;
};

// FNV-1a of this executable's bytes (/proc/self/exe; 0 when unreadable): ranks running different
// binaries are refused at start.
std::uint64_t executable_hash();

}  // namespace dtppo::cli
