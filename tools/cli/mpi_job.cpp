#include "mpi_job.h"

#include <cstdlib>
#include <fstream>
#include <vector>

#include "command.h"
#include "dtppo/formats/primitives.h"
#ifdef DTPPO_HAVE_MPI
#include <mpi.h>

#include "dist/mpi_collective.h"
#endif

namespace dtppo::cli {
namespace {

// The first of `names` set to a non-negative integer (-1 when none is).
int env_int(std::initializer_list<const char*> names) {
  for (const char* n : names)
    if (const char* v = std::getenv(n); v && *v) {
      char* end = nullptr;
      const long x = std::strtol(v, &end, 10);
      if (end && *end == '\0' && x >= 0 && x < (1L << 30)) return static_cast<int>(x);
    }
  return -1;
}

}  // namespace

LaunchInfo launch_from_environment() {
  LaunchInfo l;
  const int size = env_int({"OMPI_COMM_WORLD_SIZE", "PMI_SIZE"});
  const int rank = env_int({"OMPI_COMM_WORLD_RANK", "PMI_RANK"});
  if (size > 0) l.size = size;
  if (rank >= 0) l.rank = rank;
  return l;
}

bool MpiJob::built_with_mpi() {
#ifdef DTPPO_HAVE_MPI
  return true;
#else
  return false;
#endif
}

MpiJob::MpiJob() {
  const LaunchInfo l = launch_from_environment();
  if (l.size <= 1) return;
#ifdef DTPPO_HAVE_MPI
  int provided = 0;
  MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
  peers_ = std::make_unique<dist::MpiCollective>(MPI_COMM_WORLD);
  rank_ = peers_->rank();
  size_ = peers_->size();
#else
  throw UsageError("this dtppo was built without MPI support but runs as one of " + std::to_string(l.size) +
                   " processes of an MPI job: install libopenmpi-dev, reconfigure and rebuild "
                   "(docs/DISTRIBUTED.md), or run it without mpiexec");
#endif
}

MpiJob::~MpiJob() {
#ifdef DTPPO_HAVE_MPI
  if (peers_) {
    peers_.reset();
    MPI_Finalize();
  }
#endif
}

MpiJob::Verdict MpiJob::agree(int code) {
  Verdict v;
  if (!distributed()) {
    if (code != 0) v = {code, 0};
    return v;
  }
#ifdef DTPPO_HAVE_MPI
  int worst = code, first = code != 0 ? rank_ : size_;
  MPI_Allreduce(MPI_IN_PLACE, &worst, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  MPI_Allreduce(MPI_IN_PLACE, &first, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
  if (worst != 0) v = {worst, first};
#endif
  return v;
}

std::vector<std::uint64_t> MpiJob::gather(std::uint64_t value) {
  return peers_ ? peers_->all_gather(value) : std::vector<std::uint64_t>{value};
}

void MpiJob::abort(int code) {
#ifdef DTPPO_HAVE_MPI
  if (peers_) MPI_Abort(MPI_COMM_WORLD, code);
#endif
  (void)code;
}

std::uint64_t executable_hash() {
  std::ifstream in("/proc/self/exe", std::ios::binary);
  if (!in) return 0;
  std::uint64_t h = formats::kFnv1aOffset;
  std::vector<char> buf(1 << 16);
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    h = formats::fnv1a64(h, buf.data(), static_cast<std::size_t>(in.gcount()));
  }
  return h;
}

}  // namespace dtppo::cli
