// PPO co-training end to end on a tiny setting: it runs, it is deterministic,
// and a run resumed from a checkpoint ends bit-identical to an uninterrupted one.
#include <gtest/gtest.h>

#include <filesystem>

#include "../support/tiny_train_def.h"
#include "ppo/ppo_trainer.h"
#include "sim/map_presets.h"

using namespace dtppo;

namespace {

ppo::TrainDef tiny_def() {
  return dtppo_test::tiny_train_def();
}

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / name).string();
}

}  // namespace

TEST(PpoTrainer, RunsAndReportsFiniteStatistics) {
  ppo::PpoTrainer t(tiny_def());
  EXPECT_EQ(t.drones(), 4);
  const auto s = t.run_update();
  EXPECT_EQ(s.update, 1);
  EXPECT_EQ(s.env_steps, 18 * 4);
  EXPECT_GE(s.episodes, 2);  // every env ends within one rollout (the time limit)
  EXPECT_TRUE(std::isfinite(s.actor_loss) && std::isfinite(s.critic_loss) && std::isfinite(s.pred_loss));
  EXPECT_GT(s.entropy, 0.0);
  EXPECT_GT(s.grad_norm, 0.0);
}

TEST(PpoTrainer, SameSeedSameParameters) {
  ppo::PpoTrainer a(tiny_def()), b(tiny_def());
  for (int i = 0; i < 2; ++i) {
    a.run_update();
    b.run_update();
  }
  EXPECT_EQ(a.state_hash(), b.state_hash());
  auto other = tiny_def();
  other.seed = 6;
  ppo::PpoTrainer c(other);
  c.run_update();
  c.run_update();
  EXPECT_NE(a.state_hash(), c.state_hash());
}

TEST(PpoTrainer, ResumedRunEndsBitIdentical) {
  const auto path = temp_path("dtppo_resume_test.safetensors");
  ppo::PpoTrainer full(tiny_def());
  for (int i = 0; i < 3; ++i) full.run_update();

  {
    ppo::PpoTrainer first(tiny_def());
    first.run_update();
    first.run_update();
    first.save(path);
  }
  ppo::PpoTrainer resumed(tiny_def());
  resumed.load(path);
  EXPECT_EQ(resumed.updates_done(), 2);
  resumed.run_update();
  EXPECT_EQ(resumed.state_hash(), full.state_hash());
  EXPECT_EQ(resumed.env_steps(), full.env_steps());
}

TEST(PpoTrainer, RefusesACheckpointOfAnotherModel) {
  const auto path = temp_path("dtppo_resume_other.safetensors");
  ppo::PpoTrainer a(tiny_def());
  a.save(path);
  auto d = tiny_def();
  d.model = trainer::model_preset("quick");
  ppo::PpoTrainer b(d);
  EXPECT_THROW(b.load(path), std::runtime_error);
  EXPECT_THROW(b.load(temp_path("no_such_checkpoint.safetensors")), std::runtime_error);
}

TEST(PpoTrainer, BadDefinitionsAreClearErrors) {
  auto d = tiny_def();
  d.maps.clear();
  EXPECT_THROW(ppo::PpoTrainer{d}, std::invalid_argument);
  d = tiny_def();
  d.ppo.epochs = 0;
  EXPECT_THROW(ppo::PpoTrainer{d}, std::invalid_argument);
  d = tiny_def();
  d.model.obs_dim = 50;
  EXPECT_THROW(ppo::PpoTrainer{d}, std::invalid_argument);
}

// Chunked minibatches: with one chunk per drone (chunk = the rollout) the trainer is the whole-rollout
// path bit for bit. With short chunks the learner sees each chunk with only its context rows before it;
// its mean actions must still be the runtime's over the full history (rollout_mu_gap), so a wrong context
// would fail here. 36 steps in chunks of 10 with a 20-step window: the last chunk's context starts at 11.
TEST(PpoTrainer, ChunkedMinibatches) {
  auto whole = tiny_def();
  whole.sim.episode.max_seconds = 3.0;  // 36 decision steps
  auto one_chunk = whole;
  one_chunk.ppo.chunk_steps = 36;
  ppo::PpoTrainer a(whole), b(one_chunk);
  a.run_update();
  b.run_update();
  EXPECT_EQ(a.state_hash(), b.state_hash());
  auto chunked = whole;
  chunked.ppo.chunk_steps = 10;
  chunked.ppo.minibatches = 8;
  ppo::PpoTrainer c(chunked);
  for (int u = 0; u < 2; ++u) {  // the second rollout runs a trained policy, not the initial one
    const auto s = c.run_update();
    EXPECT_TRUE(std::isfinite(s.actor_loss) && std::isfinite(s.critic_loss));
    EXPECT_LT(s.rollout_mu_gap, 1e-5) << "update " << s.update;
  }
  EXPECT_NE(c.state_hash(), a.state_hash());
  auto bad = tiny_def();
  bad.ppo.chunk_steps = -1;
  EXPECT_THROW(ppo::PpoTrainer{bad}, std::invalid_argument);
}

// ppo.minibatch_samples bounds every learner batch: the batches it makes are the ppo.minibatches ones
// when the counts agree (bit for bit), the minibatch count follows from the rollout otherwise, a unit
// larger than the bound is refused, and the memory estimate grows with the batch, not with the rollout.
TEST(PpoTrainer, MinibatchSamplesBoundTheLearnerBatch) {
  auto by_count = tiny_def();  // 4 drones x 18 steps, 2 minibatches of 2 drones = 36 samples
  auto by_samples = by_count;
  by_samples.ppo.minibatches = 1;  // ignored
  by_samples.ppo.minibatch_samples = 36;
  EXPECT_EQ(ppo::batch_geometry(by_samples).groups, 2);
  ppo::PpoTrainer a(by_count), b(by_samples);
  a.run_update();
  b.run_update();
  EXPECT_EQ(a.state_hash(), b.state_hash());
  auto small = by_count;
  small.ppo.chunk_steps = 6;
  small.ppo.minibatch_samples = 12;  // 12 units of 6 steps, 2 per batch
  const auto g = ppo::batch_geometry(small);
  EXPECT_EQ(g.units, 12);
  EXPECT_EQ(g.groups, 6);
  EXPECT_LE(g.max_batch_samples(), 12);
  ppo::PpoTrainer c(small);
  EXPECT_LT(c.run_update().rollout_mu_gap, 1e-5);
  auto bad = by_count;
  bad.ppo.minibatch_samples = 10;  // one unit is 18 steps
  EXPECT_THROW(ppo::PpoTrainer{bad}, std::invalid_argument);
  // Estimate: twice the rollout at the same bound, the same learner bytes; twice the batch, about twice.
  auto longer = small;
  longer.sim.episode.max_seconds = 3.0;
  EXPECT_DOUBLE_EQ(ppo::estimate_memory(longer).learner_bytes, ppo::estimate_memory(small).learner_bytes);
  EXPECT_GT(ppo::estimate_memory(longer).rollout_bytes, ppo::estimate_memory(small).rollout_bytes);
  auto wider = small;
  wider.ppo.minibatch_samples = 24;
  const double r = ppo::estimate_memory(wider).learner_bytes / ppo::estimate_memory(small).learner_bytes;
  EXPECT_GT(r, 1.5);
  EXPECT_LT(r, 2.5);
}

// per_axis does not fly a[3]: it must not be trained (no gradient into its mean or log-std), and the
// flown components still are. Adam leaves a parameter with an all-zero gradient exactly unchanged.
TEST(PpoTrainer, PerAxisDoesNotTrainTheUnflownComponent) {
  auto def = tiny_def();
  def.sim.flight.action_mapping = sim::ActionMapping::PerAxis;
  ppo::PpoTrainer t(def);
  const auto& m = t.model();
  const int A = m.config().act_dim, H = m.config().head_hidden;
  auto snapshot = [&] {
    std::vector<float> v(m.param("actor.w2"), m.param("actor.w2") + static_cast<std::size_t>(A) * H);
    v.insert(v.end(), m.param("actor.b2"), m.param("actor.b2") + A);
    v.insert(v.end(), m.param("actor.log_std"), m.param("actor.log_std") + A);
    return v;
  };
  const auto before = snapshot();
  t.run_update();
  t.run_update();
  const auto after = snapshot();
  auto changed = [&](int comp) {
    bool any = false;
    for (int k = 0; k < H; ++k) any = any || before[comp * H + k] != after[comp * H + k];
    const std::size_t b = static_cast<std::size_t>(A) * H;
    any = any || before[b + comp] != after[b + comp] || before[b + A + comp] != after[b + A + comp];
    return any;
  };
  EXPECT_FALSE(changed(3));
  for (int comp = 0; comp < 3; ++comp) EXPECT_TRUE(changed(comp)) << comp;
}
