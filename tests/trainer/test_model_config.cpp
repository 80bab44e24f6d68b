// Presets = MODEL.md's table; model.* config keys -> ModelConfig; JSON round trip; parameter table names.
#include <gtest/gtest.h>

#include "config/config.h"
#include "model/model_config.h"
#include "model/param_table.h"

using namespace dtppo::trainer;

namespace {
ModelConfig from_config(const dtppo::config::Config& cfg) {
  ModelConfig c = model_preset(cfg.get_string("model.preset"));
  for (const char* f : kModelIntFields)
    if (auto v = cfg.get_int(std::string("model.") + f); v != 0) set_model_field(c, f, std::to_string(v));
  set_model_field(c, "encoder", cfg.get_string("model.encoder"));
  set_model_field(c, "temporal_mode", cfg.get_string("model.temporal_mode"));
  c.residual = cfg.get_bool("model.residual");
  c.validate();
  return c;
}
}  // namespace

TEST(trainer_ModelConfig, PresetsAreTheModelMdTable) {
  const ModelConfig p = model_preset("paper"), q = model_preset("quick"), m = model_preset("mcu");
  EXPECT_EQ(p.to_json(),
            R"({"obs_dim":91,"act_dim":4,"n_neighbors":4,"d_model":149,"n_heads":6,"head_dim":25,"mlp_ratio":4,"n_spatial_layers":3,"d_temporal":149,"n_temporal_layers":3,"window":20,"head_hidden":149,"encoder":"dual_t","temporal_mode":"window","residual":true})");
  EXPECT_EQ(q.d_model, 64); EXPECT_EQ(q.n_heads, 4); EXPECT_EQ(q.head_dim, 16); EXPECT_EQ(q.mlp_ratio, 4);
  EXPECT_EQ(q.n_spatial_layers, 2); EXPECT_EQ(q.n_temporal_layers, 2); EXPECT_EQ(q.head_hidden, 64);
  EXPECT_EQ(m.d_model, 32); EXPECT_EQ(m.n_heads, 2); EXPECT_EQ(m.head_dim, 16); EXPECT_EQ(m.mlp_ratio, 2);
  EXPECT_EQ(m.d_temporal, 32); EXPECT_EQ(m.head_hidden, 32);
  EXPECT_EQ(p.n_tokens(), 16);
  EXPECT_EQ(p.feat_dim(), 97);
  EXPECT_THROW(model_preset("huge"), std::invalid_argument);
}

TEST(trainer_ModelConfig, ConfigKeysOverrideThePreset) {
  dtppo::config::Config cfg(dtppo::config::toolkit_schema());
  EXPECT_EQ(from_config(cfg), model_preset("quick"));
  cfg.set("model.preset=paper");
  cfg.set("model.window=10");
  cfg.set("model.encoder=gru_temporal");
  cfg.set("model.temporal_mode=causal");
  cfg.set("model.residual=false");
  const ModelConfig c = from_config(cfg);
  EXPECT_EQ(c.d_model, 149);
  EXPECT_EQ(c.window, 10);
  EXPECT_EQ(c.encoder, Encoder::GruTemporal);
  EXPECT_EQ(c.temporal_mode, TemporalMode::Causal);
  EXPECT_FALSE(c.residual);
  EXPECT_EQ(ModelConfig::from_json(c.to_json()), c);
  cfg.set("model.encoder=lstm");
  EXPECT_THROW(from_config(cfg), std::invalid_argument);
}

TEST(trainer_ModelConfig, ParameterTableNamesAndShapes) {
  const ParamTable t(model_preset("paper"));
  EXPECT_EQ(t.at("sp.in_o.w").shape, (std::vector<std::int64_t>{149, 97}));
  EXPECT_EQ(t.at("sp.blk2.attn.wq").shape, (std::vector<std::int64_t>{150, 149}));
  EXPECT_EQ(t.at("tp.pos").shape, (std::vector<std::int64_t>{20, 149}));
  EXPECT_EQ(t.at("pred.w1").shape, (std::vector<std::int64_t>{149, 149 + 5 * 5}));
  EXPECT_EQ(t.at("sp.exists").shape, (std::vector<std::int64_t>{2, 149}));
  EXPECT_EQ(t.find("gru.w_ih"), nullptr);
  // wq, wk, wv adjacent (fused QKV GEMM); every offset 16-aligned, no overlap.
  EXPECT_EQ(t.offset("tp.blk0.attn.wk"), t.offset("tp.blk0.attn.wq") + 150 * 149);
  std::size_t end = 0;
  for (const auto& e : t.entries()) {
    EXPECT_LE(e.offset + e.size, t.total());
    if (e.name.find("attn.wk") == std::string::npos && e.name.find("attn.wv") == std::string::npos &&
        e.name.find("attn.bk") == std::string::npos && e.name.find("attn.bv") == std::string::npos) {
      EXPECT_EQ(e.offset % 16, 0u) << e.name;
      EXPECT_GE(e.offset, end) << e.name;
    }
    end = e.offset + e.size;
  }
  ModelConfig m = model_preset("mcu");
  m.encoder = Encoder::Mlp;
  const ParamTable tm(m);
  EXPECT_EQ(tm.find("sp.dec"), nullptr);
  EXPECT_EQ(tm.at("mlp_enc.w1").shape, (std::vector<std::int64_t>{32, 5 * (97 + 4 + 2)}));
}
