#include "checkpoint.h"

#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>

#include "dtppo/formats/tensor_names.h"
#include "safetensors/safetensors.h"

namespace dtppo::trainer {

namespace st = dtppo::formats;

namespace {
const char* const kReserved[] = {
    "model", "obs_layout_version", "decision_hz", "speed_limit", "action_mapping", "config", "optimizer"};

[[noreturn]] void fail_at(const std::string& path, const std::string& msg) {
  throw std::runtime_error(path + ": " + msg);
}

std::string num(double v) {
  nlohmann::json j = v;
  return j.dump();
}
}  // namespace

void save_checkpoint(const std::string& path, const Model<float>& m, const AdamState<float>* opt,
                     const AdamConfig* opt_cfg, const CheckpointMeta& meta) {
  const ModelConfig& c = m.config();
  st::Safetensors f;
  f.metadata["model"] = c.to_json();
  f.metadata["obs_layout_version"] = std::to_string(formats::kObsLayoutVersion);
  f.metadata["decision_hz"] = num(meta.decision_hz);
  f.metadata["speed_limit"] = num(meta.speed_limit);
  f.metadata["action_mapping"] = meta.action_mapping;
  if (!meta.config_json.empty()) f.metadata["config"] = meta.config_json;
  for (const auto& kv : meta.extra) {
    for (const char* r : kReserved)
      if (kv.first == r)
        throw std::runtime_error(path + ": checkpoint metadata key '" + kv.first + "' is reserved");
    f.metadata[kv.first] = kv.second;
  }
  for (const auto& e : m.table().entries())
    f.tensors.push_back(st::tensor_f32(e.name, e.shape, m.params.data() + e.offset));
  const std::int64_t F = c.feat_dim();
  f.tensors.push_back(st::tensor_f32(formats::tn::kNormMean, {F}, m.norm_mean.data()));
  f.tensors.push_back(st::tensor_f32(formats::tn::kNormVar, {F}, m.norm_var.data()));
  if (opt != nullptr) {
    if (opt->m.size() != m.params.size() || opt->v.size() != m.params.size())
      throw std::runtime_error(path + ": optimizer state does not match the model's parameter buffer");
    nlohmann::ordered_json oj;
    const AdamConfig ac = opt_cfg != nullptr ? *opt_cfg : AdamConfig{};
    oj["type"] = "adam";
    oj["lr"] = ac.lr;
    oj["beta1"] = ac.beta1;
    oj["beta2"] = ac.beta2;
    oj["eps"] = ac.eps;
    f.metadata["optimizer"] = oj.dump();
    for (const auto& e : m.table().entries())
      f.tensors.push_back(st::tensor_f32("opt.m." + e.name, e.shape, opt->m.data() + e.offset));
    for (const auto& e : m.table().entries())
      f.tensors.push_back(st::tensor_f32("opt.v." + e.name, e.shape, opt->v.data() + e.offset));
    const std::int64_t step = opt->step;
    f.tensors.push_back(st::tensor_i64("opt.step", {1}, &step));
  }
  st::write_safetensors(path, f);
}

Checkpoint load_checkpoint(const std::string& path) {
  const st::Safetensors f = st::read_safetensors(path);
  auto fail = [&](const std::string& msg) { fail_at(path, msg); };
  auto md = [&](const char* k) -> const std::string& {
    auto it = f.metadata.find(k);
    if (it == f.metadata.end()) fail_at(path, std::string("checkpoint metadata has no '") + k + "'");
    return it->second;
  };
  ModelConfig cfg;
  try {
    cfg = ModelConfig::from_json(md("model"));
  } catch (const std::invalid_argument& e) {
    fail(e.what());
  }
  if (md("obs_layout_version") != std::to_string(formats::kObsLayoutVersion))
    fail("obs_layout_version " + md("obs_layout_version") + " (this build reads " +
         std::to_string(formats::kObsLayoutVersion) + ")");
  Checkpoint ck{Model<float>(cfg), false, {}, {}, {}, f.has_checksum};
  try {
    ck.meta.decision_hz = std::stod(md("decision_hz"));
    ck.meta.speed_limit = std::stod(md("speed_limit"));
  } catch (const std::logic_error&) {
    fail("bad decision_hz / speed_limit metadata");
  }
  if (const auto it = f.metadata.find("action_mapping"); it != f.metadata.end()) {
    if (it->second != "velocity_aviary" && it->second != "per_axis")
      fail("action_mapping metadata must be velocity_aviary or per_axis, not '" + it->second + "'");
    ck.meta.action_mapping = it->second;
  }
  for (const auto& kv : f.metadata) {
    bool reserved = false;
    for (const char* r : kReserved) reserved = reserved || kv.first == r;
    if (kv.first == "config")
      ck.meta.config_json = kv.second;
    else if (!reserved)
      ck.meta.extra[kv.first] = kv.second;
  }
  Model<float>& m = ck.model;
  std::set<std::string> used;
  auto take = [&](const std::string& name, const std::vector<std::int64_t>& shape, float* dst) {
    const st::StTensor* t = f.find(name);
    if (t == nullptr) fail("missing tensor '" + name + "'");
    if (t->shape != shape) fail("tensor '" + name + "' has the wrong shape for this model config");
    const std::vector<float> v = st::to_f32(*t);
    std::copy(v.begin(), v.end(), dst);
    used.insert(name);
  };
  for (const auto& e : m.table().entries()) take(e.name, e.shape, m.params.data() + e.offset);
  const std::int64_t F = cfg.feat_dim();
  take(formats::tn::kNormMean, {F}, m.norm_mean.data());
  take(formats::tn::kNormVar, {F}, m.norm_var.data());
  if (f.find("opt.step") != nullptr) {
    ck.has_optimizer = true;
    ck.opt.reset(m.params.size());
    for (const auto& e : m.table().entries()) {
      take("opt.m." + e.name, e.shape, ck.opt.m.data() + e.offset);
      take("opt.v." + e.name, e.shape, ck.opt.v.data() + e.offset);
    }
    const std::vector<std::int64_t> s = st::to_i64(*f.find("opt.step"));
    if (s.size() != 1) fail("opt.step must hold one value");
    ck.opt.step = s[0];
    used.insert("opt.step");
    try {
      const nlohmann::json oj = nlohmann::json::parse(md("optimizer"));
      ck.opt_cfg.lr = oj.at("lr").get<double>();
      ck.opt_cfg.beta1 = oj.at("beta1").get<double>();
      ck.opt_cfg.beta2 = oj.at("beta2").get<double>();
      ck.opt_cfg.eps = oj.at("eps").get<double>();
    } catch (const nlohmann::json::exception& e) {
      fail(std::string("bad optimizer metadata: ") + e.what());
    }
  }
  for (const auto& t : f.tensors)
    if (used.count(t.name) == 0) fail("unexpected tensor '" + t.name + "' (not part of this model variant)");
  return ck;
}

}  // namespace dtppo::trainer
