// ppo::Collective over an MPI communicator (Open MPI, MPICH): the trainer's sums are MPI_Allreduce calls
// on MPI_COMM_WORLD or any communicator the caller passes. MPI must be initialised (MPI_Init_thread with
// at least MPI_THREAD_FUNNELED: the trainer's pool threads never call MPI) and outlive this object; the
// caller owns MPI_Init/MPI_Finalize. Errors abort the job (MPI's default handler), so a dead peer ends
// every rank rather than leaving one blocked.
#pragma once

#include <mpi.h>

#include "ppo/collective.h"

namespace dtppo::dist {

class MpiCollective final : public ppo::Collective {
 public:
  explicit MpiCollective(MPI_Comm comm = MPI_COMM_WORLD);
  int rank() const override { return rank_; }
  int size() const override { return size_; }
  void sum(float* data, std::size_t n) override;
  void sum(double* data, std::size_t n) override;
  void sum(std::uint64_t* data, std::size_t n) override;
  void max(double* data, std::size_t n) override;
  std::vector<std::uint64_t> all_gather(std::uint64_t value) override;

 private:
  MPI_Comm comm_;
  int rank_ = 0, size_ = 1;
};

}  // namespace dtppo::dist
