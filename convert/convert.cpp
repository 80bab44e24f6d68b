// checkpoint -> float32 blob (`dtppo convert`); the fixed-point path continues in quantize.cpp.
#include "convert.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <stdexcept>

#include "convert_internal.h"
#include "dtppo/dtppo_rt.h"
#include "dtppo/formats/host/blob_writer.h"
#include "dtppo/formats/tensors.h"

namespace dtppo::formats {

using conv::shape_str;
using conv::spec_shape_str;

namespace {

const std::string& meta(const Safetensors& ck, const char* key) {
  auto it = ck.metadata.find(key);
  if (it == ck.metadata.end())
    throw std::runtime_error(std::string("checkpoint: no metadata key '") + key + "'");
  return it->second;
}

double meta_number(const Safetensors& ck, const char* key) {
  const std::string& v = meta(ck, key);
  std::size_t used = 0;
  double d = 0;
  try {
    d = std::stod(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != v.size() || !std::isfinite(d))
    throw std::runtime_error(std::string("checkpoint: metadata '") + key + "' is not a number: '" + v + "'");
  return d;
}

bool is_model_prefix(const std::string& n) {
  for (const char* p : {"norm.", "sp.", "tp.", "ns.", "mlp_enc.", "gru.", "res.", "actor."})
    if (n.rfind(p, 0) == 0) return true;
  return false;
}

// The checkpoint's "shield" metadata (the training run flew behind the range shield) as the blob's
// shield tensors (SPEC.md, "Range shield").
void shield_from_json(const std::string& text, const ModelConfig& cfg, BlobContents* bc) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const std::exception&) {
    throw std::runtime_error("checkpoint: shield metadata is not JSON");
  }
  static const char* const kKeys[DTPPO_SHIELD_PARAMS] = {
      "obstacle_margin", "drone_margin", "brake_accel", "reaction_time",  "lag",
      "passes",          "radius",       "range",       "face_tolerance", "circle_tolerance"};
  std::vector<float> params;
  for (const char* k : kKeys) {
    // A checkpoint written before face_tolerance or circle_tolerance flew without face lines or circles.
    const std::string key(k);
    if ((key == "face_tolerance" || key == "circle_tolerance") && j.is_object() && !j.contains(k)) {
      params.push_back(0.0f);
      continue;
    }
    if (!j.is_object() || !j.contains(k) || !j.at(k).is_number())
      throw std::runtime_error(std::string("checkpoint: shield metadata needs a number '") + k + "'");
    params.push_back(j.at(k).get<float>());
  }
  if (cfg.obs_dim <= DTPPO_OBS_RANGE_SCAN)
    throw std::runtime_error("checkpoint: a shield needs a range scan");
  const std::size_t n_rays = cfg.obs_dim - DTPPO_OBS_RANGE_SCAN;
  if (!j.contains("rays") || !j.at("rays").is_array() || j.at("rays").size() != n_rays)
    throw std::runtime_error("checkpoint: shield metadata needs 'rays': " + std::to_string(n_rays) +
                             " unit vectors (obs_dim - 73)");
  std::vector<float> rays;
  for (const auto& r : j.at("rays")) {
    if (!r.is_array() || r.size() != 3 || !r[0].is_number() || !r[1].is_number() || !r[2].is_number())
      throw std::runtime_error("checkpoint: shield metadata: every ray is [x, y, z]");
    for (int a = 0; a < 3; ++a) rays.push_back(r[static_cast<std::size_t>(a)].get<float>());
  }
  bc->tensors[kShieldParamsName] = std::move(params);
  bc->tensors[kShieldRaysName] = std::move(rays);
}

}  // namespace

ConvertResult convert_checkpoint(const Safetensors& ck, const ConvertOptions& opt) {
  if (opt.dtype != "f32" && opt.dtype != "fixed")
    throw std::runtime_error("--dtype must be f32 or fixed, not '" + opt.dtype + "'");
  if (opt.weights != "auto" && opt.weights != "i8" && opt.weights != "i16")
    throw std::runtime_error("--weights must be auto, i8 or i16, not '" + opt.weights + "'");
  if (opt.dtype == "fixed" && opt.calib == nullptr && opt.calib_path.empty())
    throw std::runtime_error("--dtype fixed needs --calib OBS_FILE (recorded decision inputs)");
  ConvertResult r;
  r.config = config_from_json(meta(ck, kMetaModel));
  const double layout = meta_number(ck, kMetaObsLayout);
  if (layout < 1 || layout > 1e6 || layout != std::floor(layout))
    throw std::runtime_error("checkpoint: obs_layout_version must be a positive integer");
  const double hz = meta_number(ck, kMetaDecisionHz);
  if (!(hz > 0) || hz > 1e6) throw std::runtime_error("checkpoint: decision_hz must be in (0, 1e6]");
  const double speed = meta_number(ck, kMetaSpeedLimit);
  if (!(speed > 0) || speed > 1e3)
    throw std::runtime_error("checkpoint: speed_limit must be in (0, 1000] m/s");
  std::uint32_t mapping = DTPPO_ACTION_MAPPING_VELOCITY_AVIARY;
  if (const auto it = ck.metadata.find(kMetaActionMapping); it != ck.metadata.end()) {
    if (it->second == "per_axis")
      mapping = DTPPO_ACTION_MAPPING_PER_AXIS;
    else if (it->second != "velocity_aviary")
      throw std::runtime_error("checkpoint: action_mapping must be velocity_aviary or per_axis, not '" +
                               it->second + "'");
  }
  r.bundle =
      BlobBundle{static_cast<std::uint32_t>(layout), static_cast<std::uint32_t>(std::lround(hz * 1000.0)),
                 static_cast<float>(speed), 1.0f, mapping};
  if (r.config.act_dim != DTPPO_RT_ACT_DIM)
    throw std::runtime_error("checkpoint: act_dim " + std::to_string(r.config.act_dim) +
                             " (the runtime serves 4-D actions)");

  BlobContents bc;
  if (const auto it = ck.metadata.find(kMetaShield); it != ck.metadata.end()) {
    shield_from_json(it->second, r.config, &bc);
    r.bundle.shield = DTPPO_SHIELD_RANGE;
  }
  bc.config = r.config;
  bc.bundle = r.bundle;
  bc.arena_bytes = static_cast<std::uint32_t>(dtppo_rt_arena_bytes_for_config(&r.config));
  std::set<std::string> wanted;
  for_each_tensor(r.config, [&](std::uint32_t, const TensorSpec& s) {
    wanted.insert(s.name);
    const StTensor* t = ck.find(s.name);
    if (t == nullptr) throw std::runtime_error(std::string("checkpoint: missing tensor '") + s.name + "'");
    const std::vector<std::int64_t> want(s.shape, s.shape + s.ndim);
    if (t->shape != want)
      throw std::runtime_error(std::string("checkpoint: tensor '") + s.name + "' has shape " +
                               shape_str(t->shape) + ", the model config needs " + spec_shape_str(s));
    if (t->dtype != StDtype::F32 && t->dtype != StDtype::F64)
      throw std::runtime_error(std::string("checkpoint: tensor '") + s.name + "' is " + dtype_name(t->dtype) +
                               ", expected F32 or F64");
    std::vector<float> v = to_f32(*t);
    for (float x : v)
      if (!std::isfinite(x))
        throw std::runtime_error(std::string("checkpoint: tensor '") + s.name + "' is not finite");
    if (std::string(s.name) == tn::kNormVar)
      for (float x : v)
        if (x < 0) throw std::runtime_error("checkpoint: norm.var has a negative entry");
    bc.tensors[s.name] = std::move(v);
  });
  for (const auto& t : ck.tensors) {
    if (wanted.count(t.name) != 0) continue;
    const bool known_extra = t.name.rfind("opt.", 0) == 0 || t.name.rfind("pred.", 0) == 0 ||
                             t.name.rfind("critic.", 0) == 0 || t.name == "actor.log_std";
    if (!known_extra && is_model_prefix(t.name))
      throw std::runtime_error("checkpoint: tensor '" + t.name + "' is not part of a " +
                               encoder_name(r.config.encoder) +
                               " model with this config (config/weights mismatch?)");
    r.ignored.push_back(t.name);
  }
  r.blob = write_blob(bc);
  if (opt.dtype == "fixed") {
    const CalibData loaded = opt.calib == nullptr ? read_calib(opt.calib_path, r.config) : CalibData{};
    const CalibData& cd = opt.calib != nullptr ? *opt.calib : loaded;
    ConvertResult q = conv::convert_fixed(r, bc, cd, opt);
    q.ignored = r.ignored;
    return q;
  }
  return r;
}

}  // namespace dtppo::formats
