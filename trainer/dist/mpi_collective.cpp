#include "dist/mpi_collective.h"

#include <climits>
#include <stdexcept>

namespace dtppo::dist {
namespace {

// MPI counts are int: a buffer longer than INT_MAX elements goes in pieces (a 2M-parameter model is far
// below; the loop keeps a bigger one correct).
template <class T>
void allreduce(T* data, std::size_t n, MPI_Datatype type, MPI_Op op, MPI_Comm comm) {
  while (n > 0) {
    const int count = n > static_cast<std::size_t>(INT_MAX) ? INT_MAX : static_cast<int>(n);
    MPI_Allreduce(MPI_IN_PLACE, data, count, type, op, comm);
    data += count;
    n -= static_cast<std::size_t>(count);
  }
}

}  // namespace

MpiCollective::MpiCollective(MPI_Comm comm) : comm_(comm) {
  int initialised = 0;
  MPI_Initialized(&initialised);
  if (!initialised) throw std::logic_error("MpiCollective: MPI is not initialised");
  MPI_Comm_rank(comm_, &rank_);
  MPI_Comm_size(comm_, &size_);
}

void MpiCollective::sum(float* data, std::size_t n) {
  allreduce(data, n, MPI_FLOAT, MPI_SUM, comm_);
}
void MpiCollective::sum(double* data, std::size_t n) {
  allreduce(data, n, MPI_DOUBLE, MPI_SUM, comm_);
}
void MpiCollective::sum(std::uint64_t* data, std::size_t n) {
  allreduce(data, n, MPI_UINT64_T, MPI_SUM, comm_);
}
void MpiCollective::max(double* data, std::size_t n) {
  allreduce(data, n, MPI_DOUBLE, MPI_MAX, comm_);
}

std::vector<std::uint64_t> MpiCollective::all_gather(std::uint64_t value) {
  std::vector<std::uint64_t> all(static_cast<std::size_t>(size_));
  MPI_Allgather(&value, 1, MPI_UINT64_T, all.data(), 1, MPI_UINT64_T, comm_);
  return all;
}

}  // namespace dtppo::dist
