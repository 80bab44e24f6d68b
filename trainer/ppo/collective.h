// What the trainer needs from its peers in a data-parallel run (DD-PPO style: every rank collects its own
// rollouts and learns, gradients are summed with an allreduce, no parameter server). Every rank calls the
// same operations in the same order with buffers of the same length; the trainer does, as long as the
// ranks run the same config. The trainer calls these from its own thread only, never from the pool.
// `SoloCollective` is the one-process case: the identity; `dist/mpi_collective.h` runs it over MPI.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace dtppo::ppo {

class Collective {
 public:
  virtual ~Collective() = default;
  virtual int rank() const = 0;
  virtual int size() const = 0;
  // In place: every rank ends with the element-wise sum (max) over ranks.
  virtual void sum(float* data, std::size_t n) = 0;
  virtual void sum(double* data, std::size_t n) = 0;
  virtual void sum(std::uint64_t* data, std::size_t n) = 0;
  virtual void max(double* data, std::size_t n) = 0;
  // Every rank's `value`, indexed by rank, on every rank.
  virtual std::vector<std::uint64_t> all_gather(std::uint64_t value) = 0;
};

class SoloCollective final : public Collective {
 public:
  int rank() const override { return 0; }
  int size() const override { return 1; }
  void sum(float*, std::size_t) override {}
  void sum(double*, std::size_t) override {}
  void sum(std::uint64_t*, std::size_t) override {}
  void max(double*, std::size_t) override {}
  std::vector<std::uint64_t> all_gather(std::uint64_t value) override { return {value}; }
};

}  // namespace dtppo::ppo
