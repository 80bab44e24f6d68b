// dtppo convert / inspect: a random-weight checkpoint written as the trainer
// writes it (safetensors + "model" metadata + critic/pred/opt extras) becomes a
// blob the runtime runs with reference parity; bad checkpoints get one-line
// errors; the CLI writes blobs and C arrays that compile.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "../runtime/convert_test_util.h"
#include "../runtime/rt_test_util.h"
#include "convert.h"
#include "dtppo/formats/host/blob_writer.h"

namespace dtppo::formats {
namespace {

Safetensors make_checkpoint(const ModelConfig& cfg, const reference::Weights& w) {
  Safetensors ck;
  ck.metadata[kMetaModel] = config_to_json(cfg);
  ck.metadata[kMetaObsLayout] = "1";
  ck.metadata[kMetaDecisionHz] = "48";
  ck.metadata[kMetaSpeedLimit] = "0.25";
  for (const auto& [name, v] : w) {
    std::vector<std::int64_t> shape;
    bool found = false;
    for_each_tensor(cfg, [&](std::uint32_t, const TensorSpec& s) {
      if (name == s.name) {
        shape.assign(s.shape, s.shape + s.ndim);
        found = true;
      }
    });
    if (!found) shape = reference::extra_shape(cfg, name);
    ck.tensors.push_back(tensor_f64(name, shape, v.data()));  // F64 like a double-precision trainer
  }
  const double m[3] = {0.1, 0.2, 0.3};
  ck.tensors.push_back(tensor_f64("opt.adam.m", {3}, m));
  return ck;
}

std::string tmp_path(const std::string& leaf) {
  return ::testing::TempDir() + "dtppo_conv_" + leaf;
}

TEST(Convert, CheckpointToBlobKeepsReferenceParity) {
  for (std::uint32_t enc = 0; enc <= 3; ++enc) {
    ModelConfig cfg = test::small_config(enc, enc == DTPPO_ENCODER_DUAL_T ? 1u : 0u);
    const auto w = reference::random_weights(cfg, 40 + enc, true);
    const auto r = convert_checkpoint(make_checkpoint(cfg, w), ConvertOptions{});
    EXPECT_EQ(r.ignored.size(), 10u);  // critic x4, log_std, pred x4, opt
    AlignedBlob blob = aligned_copy(r.blob.data(), r.blob.size());
    std::vector<std::uint8_t> arena(dtppo_rt_arena_bytes_for_config(&cfg) + 16);
    auto* ar = arena.data() + ((16u - (reinterpret_cast<std::uintptr_t>(arena.data()) & 15u)) & 15u);
    const dtppo_rt_feed feed{1, cfg.obs_dim, cfg.n_neighbors, 48000};
    dtppo_rt_ctx ctx;
    ASSERT_EQ(dtppo_rt_init(&ctx, blob.data(), blob.size, ar, arena.size() - 16, &feed), DTPPO_RT_OK);
    const reference::Model ref(cfg, w);
    const auto ep = reference::random_episode(cfg, 2 * cfg.window, 2, 3);
    double err = 0;
    for (std::size_t t = 0; t < ep.size(); ++t) {
      auto s = test::to_rt(ep[t]);
      float a[4];
      ASSERT_EQ(dtppo_rt_step(&ctx, &s.agents[0], &s.agents[1], s.n_neighbors, a), DTPPO_RT_OK);
      const auto e = ref.action(std::vector<reference::StepInput>(ep.begin(), ep.begin() + t + 1));
      for (int i = 0; i < 4; ++i) err = std::max(err, std::fabs(e[i] - a[i]));
    }
    EXPECT_LE(err, 1e-5) << encoder_name(enc);
  }
}

TEST(Convert, BadCheckpointsGetOneLineErrors) {
  const ModelConfig cfg = test::small_config(DTPPO_ENCODER_DUAL_T, 0);
  const auto w = reference::random_weights(cfg, 1, true);
  const Safetensors good = make_checkpoint(cfg, w);
  auto expect_error = [&](Safetensors ck, const std::string& needle, ConvertOptions o = {}) {
    try {
      convert_checkpoint(ck, o);
      ADD_FAILURE() << "no error for " << needle;
    } catch (const std::runtime_error& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(needle), std::string::npos) << msg;
      EXPECT_EQ(msg.find('\n'), std::string::npos);
    }
  };
  Safetensors ck = good;
  ck.metadata.erase(kMetaModel);
  expect_error(ck, "no metadata key 'model'");
  ck = good;
  ck.metadata[kMetaDecisionHz] = "fast";
  expect_error(ck, "decision_hz");
  ck = good;
  ck.metadata[kMetaModel] = "{\"obs_dim\": 3}";
  expect_error(ck, "missing field");
  ck = good;
  for (auto it = ck.tensors.begin(); it != ck.tensors.end(); ++it)
    if (it->name == "tp.blk1.mlp.w2") {
      ck.tensors.erase(it);
      break;
    }
  expect_error(ck, "missing tensor 'tp.blk1.mlp.w2'");
  ck = good;
  for (auto& t : ck.tensors)
    if (t.name == "sp.pos") t.shape = {t.shape[1], t.shape[0]};
  expect_error(ck, "tensor 'sp.pos' has shape");
  ck = good;
  for (auto& t : ck.tensors)
    if (t.name == "actor.b2") {
      const double nan[4] = {0, NAN, 0, 0};
      t = tensor_f64("actor.b2", {4}, nan);
    }
  expect_error(ck, "not finite");
  ck = good;
  const double one = 1.0;
  ck.tensors.push_back(tensor_f64("gru.b_hh", {1}, &one));
  expect_error(ck, "not part of a dual_t model");
  ConvertOptions fixed;
  fixed.dtype = "fixed";
  expect_error(good, "needs --calib", fixed);
}

int sh(const std::string& cmd) {
  return std::system((cmd + " >/dev/null 2>&1").c_str());
}

std::string slurp(const std::string& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

TEST(Convert, CliConvertInspectAndEmitC) {
  const ModelConfig cfg = test::small_config(DTPPO_ENCODER_DUAL_T, 0);
  const auto w = reference::random_weights(cfg, 8, true);
  const std::string ckp = tmp_path("ck.safetensors"), blob = tmp_path("p.blob"), csrc = tmp_path("p.c");
  write_safetensors(ckp, make_checkpoint(cfg, w));
  const std::string dtppo = std::string(DTPPO_BIN_DIR) + "/dtppo";
  ASSERT_EQ(sh(dtppo + " convert " + ckp + " -o " + blob), 0);
  const AlignedBlob b = read_blob_file(blob);
  BlobView v;
  ASSERT_EQ(v.open(b.data(), b.size), DTPPO_FMT_OK);
  ASSERT_EQ(std::system((dtppo + " inspect " + blob + " > " + tmp_path("inspect.txt")).c_str()), 0);
  const std::string out = slurp(tmp_path("inspect.txt"));
  EXPECT_NE(out.find("encoder dual_t"), std::string::npos);
  EXPECT_NE(out.find("sp.blk1.attn.wq"), std::string::npos);
  EXPECT_NE(out.find("arena:"), std::string::npos);
  EXPECT_NE(out.find("decision rate 48 Hz"), std::string::npos);
  ASSERT_EQ(std::system((dtppo + " inspect " + ckp + " > " + tmp_path("inspect2.txt")).c_str()), 0);
  EXPECT_NE(slurp(tmp_path("inspect2.txt")).find("opt.adam.m"), std::string::npos);
  ASSERT_EQ(sh(dtppo + " convert " + ckp + " -o " + csrc + " --emit c --name my_policy"), 0);
  const std::string hdr = slurp(tmp_path("p.h"));
  EXPECT_NE(hdr.find("MY_POLICY_ARENA_BYTES"), std::string::npos);
  EXPECT_EQ(sh("cc -std=c11 -Wall -Wextra -Werror -c " + csrc + " -o " + tmp_path("p.o")), 0);
  EXPECT_EQ(sh("c++ -std=c++17 -Wall -Werror -x c++ -c " + csrc + " -o " + tmp_path("pp.o")), 0);
  // fixed point through the CLI: --calib file in the documented format
  {
    const auto ep = reference::random_episode(cfg, cfg.window + 4, 2, 4);
    const CalibData cd = test::calib_from(cfg, {ep});
    const std::string calib = tmp_path("calib.safetensors"), qblob = tmp_path("q.blob");
    write_safetensors(calib, calib_to_safetensors(cd));
    ASSERT_EQ(std::system((dtppo + " convert " + ckp + " -o " + qblob + " --dtype fixed --calib " + calib +
                           " 2> " + tmp_path("report.txt"))
                              .c_str()),
              0);
    EXPECT_NE(slurp(tmp_path("report.txt")).find("tp.ln"), std::string::npos);
    ASSERT_EQ(std::system((dtppo + " inspect " + qblob + " > " + tmp_path("inspect3.txt")).c_str()), 0);
    const std::string q = slurp(tmp_path("inspect3.txt"));
    EXPECT_NE(q.find("(fixed point)"), std::string::npos) << q;
    EXPECT_NE(q.find("per-channel scales"), std::string::npos);
    EXPECT_NE(q.find("fx.params"), std::string::npos);
    EXPECT_EQ(WEXITSTATUS(sh(dtppo + " convert " + ckp + " -o " + qblob + " --dtype fixed --calib " + ckp)),
              2);
  }
  // bad input: exit 2 with one line
  std::ofstream(tmp_path("junk.bin")) << "DTPBjunk";
  EXPECT_EQ(WEXITSTATUS(sh(dtppo + " inspect " + tmp_path("junk.bin"))), 2);
  EXPECT_EQ(WEXITSTATUS(sh(dtppo + " convert " + tmp_path("junk.bin") + " -o " + blob)), 2);
  EXPECT_EQ(WEXITSTATUS(sh(dtppo + " convert " + ckp + " -o " + blob + " --dtype fixed")), 2);
}

}  // namespace
}  // namespace dtppo::formats
