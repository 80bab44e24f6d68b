// Data-parallel PPO under `mpiexec -n 2` (ctest runs it so): a 2-rank update equals a 1-rank update over
// the same maps, the ranks' parameters stay identical, a checkpoint resumes on the same or another rank
// count, and ranks that drift apart are stopped by name. Every rank runs every test; no assertion may
// skip a collective, so comparisons are EXPECTs and the collectives come first.
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "../support/tiny_train_def.h"
#include "dist/mpi_collective.h"
#include "ppo/ppo_trainer.h"

using namespace dtppo;

namespace {

// 3 maps on 2 ranks: an uneven split (2 maps and 1), with the imitation teacher and the normaliser on.
ppo::TrainDef tiny_def() {
  ppo::TrainDef d = dtppo_test::tiny_train_def();
  d.sim.episode.random_starts = true;
  d.maps = {"I-10", "II-25", "III-10"};
  d.ppo.minibatches = 3;
  d.ppo.imitation_coef = 0.5;
  d.total_updates = 10;
  return d;
}

float max_abs_diff(const trainer::AVec<float>& a, const trainer::AVec<float>& b) {
  float m = a.size() == b.size() ? 0.0f : INFINITY;
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i) m = std::max(m, std::fabs(a[i] - b[i]));
  return m;
}

float max_abs(const trainer::AVec<float>& a) {
  float m = 0;
  for (float x : a) m = std::max(m, std::fabs(x));
  return m;
}

// Relative agreement of two logged numbers (the ranks' sums are reordered float additions).
void expect_close(double a, double b, const char* what) {
  EXPECT_NEAR(a, b, 1e-9 + 1e-6 * std::max(std::fabs(a), std::fabs(b))) << what;
}

}  // namespace

// Tolerance: the same samples, the same noise and the same minibatches; only the order of float sums
// differs (each rank's backward sums its own rows, then the allreduce adds the ranks). After one update
// (6 Adam steps of lr 5e-4) the parameters agree to 1e-6 absolute, against steps of ~5e-4 each.
TEST(DistTrainer, TwoRankUpdateEqualsOneRankUpdateOverTheSameMaps) {
  dist::MpiCollective peers;
  ASSERT_EQ(peers.size(), 2) << "run under mpiexec -n 2";
  ppo::PpoTrainer whole(tiny_def());
  ppo::PpoTrainer part(tiny_def(), &peers);
  EXPECT_EQ(part.drones(), peers.rank() == 0 ? 2 : 4);  // maps [0, 1) and [1, 3): uneven shards
  const auto before = part.model().params;
  const ppo::UpdateStats a = whole.run_update(), b = part.run_update();
  EXPECT_EQ(a.env_steps, b.env_steps);
  EXPECT_EQ(a.episodes, b.episodes);
  expect_close(a.mean_reward, b.mean_reward, "mean_reward");
  expect_close(a.success_rate, b.success_rate, "success_rate");
  expect_close(a.abs_r_col, b.abs_r_col, "abs_r_col");
  expect_close(a.imitation_labelled, b.imitation_labelled, "imitation_labelled");
  EXPECT_GT(a.imitation_labelled, 0.0);  // the teacher's term is part of what is compared
  EXPECT_LT(std::fabs(a.actor_loss - b.actor_loss), 1e-6) << a.actor_loss << " " << b.actor_loss;
  EXPECT_LT(std::fabs(a.critic_loss - b.critic_loss), 1e-6 * (1 + a.critic_loss));
  EXPECT_LT(std::fabs(a.pred_loss - b.pred_loss), 1e-6 * (1 + a.pred_loss));
  EXPECT_LT(std::fabs(a.imitation_loss - b.imitation_loss), 1e-6 * (1 + a.imitation_loss));
  EXPECT_LT(std::fabs(a.approx_kl - b.approx_kl), 1e-6);
  EXPECT_LT(std::fabs(a.grad_norm - b.grad_norm), 1e-5 * a.grad_norm);
  EXPECT_LT(std::fabs(a.explained_variance - b.explained_variance), 1e-5);
  EXPECT_LT(a.rollout_mu_gap, 1e-4);
  EXPECT_LT(std::fabs(a.rollout_mu_gap - b.rollout_mu_gap), 1e-5);
  const float moved = max_abs_diff(before, whole.model().params);
  EXPECT_GT(moved, 1e-4f);  // the update did something
  const float gap = max_abs_diff(whole.model().params, part.model().params);
  EXPECT_LT(gap, 1e-6f) << "moved " << moved;
  if (peers.rank() == 0)
    std::printf("2 ranks vs 1: max |parameter difference| %.3g after one update (max step %.3g)\n", gap,
                moved);
  // The normaliser's statistics: every rank's rows, merged.
  EXPECT_LT(max_abs_diff(whole.model().norm_mean, part.model().norm_mean),
            1e-5f * (1 + max_abs(whole.model().norm_mean)));
  EXPECT_LT(max_abs_diff(whole.model().norm_var, part.model().norm_var),
            1e-5f * (1 + max_abs(whole.model().norm_var)));
  EXPECT_GT(max_abs_diff(part.model().norm_var, trainer::AVec<float>(part.model().norm_var.size(), 1.0f)),
            0.0f);
}

TEST(DistTrainer, ReplicasStayIdenticalAndACheckpointResumesOnAnyRankCount) {
  dist::MpiCollective peers;
  auto def = tiny_def();
  def.replica_check_every = 1;  // every update (a mismatch would throw)
  ppo::PpoTrainer part(def, &peers);
  for (int u = 0; u < 3; ++u) part.run_update();
  const auto hashes = peers.all_gather(part.replica_hash());
  EXPECT_EQ(hashes[0], hashes[1]);

  const std::string ckpt = (std::filesystem::temp_directory_path() / "dtppo_dist_test.safetensors").string();
  part.save(ckpt);  // rank 0 writes
  double barrier = 0;
  peers.sum(&barrier, 1);  // the file is complete before rank 1 reads it
  // Same rank count: the resumed trainer holds the same state and continues bit for bit.
  ppo::PpoTrainer resumed(def, &peers);
  resumed.load(ckpt);
  EXPECT_EQ(resumed.replica_hash(), part.replica_hash());
  // One rank over all maps: the same state (nothing in a checkpoint depends on the rank count) ...
  ppo::PpoTrainer solo(def);
  solo.load(ckpt);
  EXPECT_EQ(solo.replica_hash(), part.replica_hash());
  part.run_update();
  resumed.run_update();
  solo.run_update();
  EXPECT_EQ(resumed.replica_hash(), part.replica_hash());
  // ... and the same update, to the float tolerance of the ranks' sums.
  EXPECT_LT(max_abs_diff(solo.model().params, part.model().params), 1e-6f);
  EXPECT_EQ(solo.env_steps(), part.env_steps());
  peers.sum(&barrier, 1);
  if (peers.rank() == 0) std::filesystem::remove(ckpt);
}

TEST(DistTrainer, RanksThatDriftApartAreStoppedByName) {
  dist::MpiCollective peers;
  auto def = tiny_def();
  def.replica_check_every = 1;
  if (peers.rank() == 1) def.seed = 6;  // a different initialisation on rank 1 only
  ppo::PpoTrainer part(def, &peers);
  try {
    part.run_update();
    ADD_FAILURE() << "no mismatch reported";
  } catch (const ppo::ReplicaMismatchError& e) {
    EXPECT_NE(std::string(e.what()).find("rank(s) 1 differ from rank 0"), std::string::npos) << e.what();
  }
}

// Every rank runs the tests; the job's exit code is the worst rank's.
int main(int argc, char** argv) {
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
  ::testing::InitGoogleTest(&argc, argv);
  int rc = RUN_ALL_TESTS();
  MPI_Allreduce(MPI_IN_PLACE, &rc, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  MPI_Finalize();
  return rc;
}
