// tools/cli/mpi_job.cpp compiled as a build without MPI compiles it: started by a launcher as one of
// N > 1 processes it refuses with the one line `dtppo train` prints; without a launcher, or as a job of
// one, it is a job of one and touches nothing.
#include <gtest/gtest.h>
#include <stdlib.h>

#include "command.h"
#include "mpi_job.h"

using namespace dtppo::cli;

namespace {

struct LauncherEnv {
  explicit LauncherEnv(const char* size, const char* rank) {
    setenv("OMPI_COMM_WORLD_SIZE", size, 1);
    setenv("OMPI_COMM_WORLD_RANK", rank, 1);
  }
  ~LauncherEnv() {
    unsetenv("OMPI_COMM_WORLD_SIZE");
    unsetenv("OMPI_COMM_WORLD_RANK");
  }
};

}  // namespace

TEST(MpiJobWithoutMpi, UnderALauncherOfTwoItSaysMpiIsNotBuilt) {
  ASSERT_FALSE(MpiJob::built_with_mpi());
  LauncherEnv env("2", "1");
  EXPECT_EQ(launch_from_environment().size, 2);
  EXPECT_EQ(launch_from_environment().rank, 1);
  try {
    MpiJob job;
    ADD_FAILURE() << "no error";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("built without MPI support but runs as one of 2 processes"),
              std::string::npos)
        << e.what();
  }
}

TEST(MpiJobWithoutMpi, AloneOrAsAJobOfOneItRunsAlone) {
  {
    MpiJob job;
    EXPECT_FALSE(job.distributed());
    EXPECT_EQ(job.peers(), nullptr);
  }
  LauncherEnv env("1", "0");
  MpiJob job;
  EXPECT_FALSE(job.distributed());
  EXPECT_TRUE(job.lead());
}

TEST(MpiJobWithoutMpi, GarbageInTheLauncherVariablesIsIgnored) {
  LauncherEnv env("two", "-3");
  EXPECT_EQ(launch_from_environment().size, 1);
  EXPECT_EQ(launch_from_environment().rank, 0);
}
