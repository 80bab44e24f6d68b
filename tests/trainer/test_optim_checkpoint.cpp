// Adam, clipping, determinism of 100 optimizer steps, checkpoint save/load round trip and resume.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <filesystem>

#include "model/checkpoint.h"
#include "model/optimizer.h"
#include "model_test_util.h"
#include "safetensors/safetensors.h"

using namespace dtppo::trainer;
using namespace dtppo::trainer::test;

namespace {

std::uint64_t fnv1a(const void* data, std::size_t n) {
  const auto* p = static_cast<const unsigned char*>(data);
  std::uint64_t h = 1469598103934665603ull;
  for (std::size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
  return h;
}

// n optimizer steps of a synthetic objective (value regression + log-prob + pred MSE) on quick-like sizes.
void train_steps(Model<float>& m, AdamState<float>& opt, int n, int threads, int start = 0) {
  const ModelConfig& c = m.config();
  Workspace<float> ws(threads);
  Outputs<float> o;
  for (int it = start; it < start + n; ++it) {
    SyntheticBatchSpec s;
    s.n_segments = 2;
    s.seg_len = 12;
    s.n_context = 3;
    const Batch<float> b = synthetic_batch<float>(c, s, 1000 + it);
    m.forward(b, ws, o);
    OutputGrads<float> d;
    const int NS = b.n_samples();
    d.dvalue.resize(NS);
    for (int i = 0; i < NS; ++i) d.dvalue[i] = (o.value[i] - 0.5f) / NS;
    d.dmu.resize(o.mu.size());
    for (std::size_t i = 0; i < o.mu.size(); ++i) d.dmu[i] = (o.mu[i] - 0.1f) / NS;
    d.dpred.resize(o.pred.size());
    for (std::size_t i = 0; i < o.pred.size(); ++i)
      d.dpred[i] = 0.01f * 2.0f * (o.pred[i] - o.pred_target[i]) / static_cast<float>(o.pred.size());
    d.dlog_std.assign(c.act_dim, -0.01f);
    m.zero_grad();
    m.backward(b, ws, d);
    clip_grad_norm(m.grads.data(), m.grads.size(), 0.5);
    adam_step(m.params.data(), m.grads.data(), opt, AdamConfig{}, 5e-4);
  }
}

ModelConfig small_config() {
  ModelConfig c = model_preset("mcu");
  c.obs_dim = 12;
  c.window = 6;
  return c;
}

}  // namespace

TEST(trainer_Adam, MatchesTheTorchFormula) {
  std::vector<double> p{1.0, -2.0}, g{0.5, -0.25};
  AdamState<double> s;
  s.reset(2);
  AdamConfig c;
  adam_step(p.data(), g.data(), s, c, 0.1);
  // First step: m_hat = g, v_hat = g^2 -> p -= lr * g / (|g| + eps).
  EXPECT_NEAR(p[0], 1.0 - 0.1 * 0.5 / (0.5 + 1e-5), 1e-12);
  EXPECT_NEAR(p[1], -2.0 + 0.1 * 0.25 / (0.25 + 1e-5), 1e-12);
  EXPECT_EQ(s.step, 1);
}

TEST(trainer_Adam, GlobalNormClipping) {
  std::vector<float> g{3.0f, 4.0f};
  EXPECT_NEAR(clip_grad_norm(g.data(), 2, 1.0), 5.0, 1e-9);
  EXPECT_NEAR(global_grad_norm(g.data(), 2), 1.0, 1e-5);
  std::vector<float> h{0.3f, 0.4f};
  clip_grad_norm(h.data(), 2, 1.0);
  EXPECT_EQ(h[0], 0.3f);
}

TEST(trainer_Determinism, HundredStepsAreBitIdentical) {
  for (int threads : {1, 2}) {
    std::uint64_t hp[2], hm[2];
    for (int run = 0; run < 2; ++run) {
      Model<float> m(small_config());
      m.init(42);
      AdamState<float> opt;
      opt.reset(m.params.size());
      train_steps(m, opt, 100, threads);
      hp[run] = fnv1a(m.params.data(), m.params.size() * sizeof(float));
      hm[run] = fnv1a(opt.v.data(), opt.v.size() * sizeof(float));
    }
    std::printf("[determinism] threads %d: params hash %016llx / %016llx\n", threads,
                static_cast<unsigned long long>(hp[0]), static_cast<unsigned long long>(hp[1]));
    EXPECT_EQ(hp[0], hp[1]);
    EXPECT_EQ(hm[0], hm[1]);
  }
}

TEST(trainer_Checkpoint, RoundTripAndBitExactResume) {
  const auto dir = std::filesystem::temp_directory_path() / "dtppo_trainer_ckpt_test";
  std::filesystem::create_directories(dir);
  for (ModelConfig c : {small_config(), [] {
                          ModelConfig g = small_config();
                          g.encoder = Encoder::GruTemporal;
                          g.residual = false;
                          return g;
                        }()}) {
    const std::string path = (dir / "ck.safetensors").string();
    Model<float> m(c);
    m.init(3);
    for (std::size_t i = 0; i < m.norm_mean.size(); ++i) {
      m.norm_mean[i] = 0.01f * static_cast<float>(i);
      m.norm_var[i] = 1.0f + 0.1f * static_cast<float>(i);
    }
    AdamState<float> opt;
    opt.reset(m.params.size());
    train_steps(m, opt, 5, 1);
    CheckpointMeta meta;
    meta.decision_hz = 48;
    meta.speed_limit = 0.25;
    meta.action_mapping = "per_axis";
    meta.config_json = "{\"seed\":1}";
    meta.extra["rng_state"] = "12345";
    AdamConfig ac;
    save_checkpoint(path, m, &opt, &ac, meta);

    // Metadata convention shared with the converter.
    const auto f = dtppo::formats::read_safetensors(path);
    EXPECT_EQ(f.metadata.at("model"), c.to_json());
    EXPECT_EQ(f.metadata.at("obs_layout_version"), "1");
    EXPECT_NE(f.find("norm.mean"), nullptr);
    EXPECT_NE(f.find("pred.w1"), nullptr);
    EXPECT_NE(f.find("opt.m.actor.w1"), nullptr);
    EXPECT_EQ(f.find("tp.in.w") != nullptr, c.encoder == Encoder::DualT);

    Checkpoint ck = load_checkpoint(path);
    EXPECT_EQ(ck.model.config(), c);
    ASSERT_TRUE(ck.has_optimizer);
    EXPECT_EQ(ck.opt.step, 5);
    EXPECT_EQ(0, std::memcmp(ck.model.params.data(), m.params.data(), m.params.size() * sizeof(float)));
    EXPECT_EQ(ck.model.norm_var, m.norm_var);
    EXPECT_EQ(ck.meta.config_json, "{\"seed\":1}");
    EXPECT_EQ(ck.meta.extra.at("rng_state"), "12345");
    EXPECT_DOUBLE_EQ(ck.meta.decision_hz, 48);
    EXPECT_EQ(ck.meta.action_mapping, "per_axis");

    // Resume: 5 more steps from the checkpoint == 5 more steps in memory, bit for bit.
    train_steps(m, opt, 5, 1, 5);
    train_steps(ck.model, ck.opt, 5, 1, 5);
    EXPECT_EQ(0, std::memcmp(ck.model.params.data(), m.params.data(), m.params.size() * sizeof(float)));
  }
  // A checkpoint of another variant does not load silently as this one: tensors are checked.
  std::filesystem::remove_all(dir);
}

TEST(trainer_Checkpoint, RejectsMismatchedTensors) {
  const auto dir = std::filesystem::temp_directory_path() / "dtppo_trainer_ckpt_bad";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "bad.safetensors").string();
  Model<float> m(small_config());
  m.init(1);
  save_checkpoint(path, m, nullptr, nullptr, CheckpointMeta{});
  auto f = dtppo::formats::read_safetensors(path);
  ModelConfig other = small_config();
  other.d_model = 16;
  f.metadata["model"] = other.to_json();
  dtppo::formats::write_safetensors(path, f);
  EXPECT_THROW(load_checkpoint(path), std::runtime_error);
  std::filesystem::remove_all(dir);
}
