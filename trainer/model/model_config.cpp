#include "model_config.h"

#include <nlohmann/json.hpp>
#include <stdexcept>

namespace dtppo::trainer {

const char* const kModelIntFields[12] = {"obs_dim",  "act_dim",          "n_neighbors", "d_model",
                                         "n_heads",  "head_dim",         "mlp_ratio",   "n_spatial_layers",
                                         "d_temporal", "n_temporal_layers", "window",   "head_hidden"};

namespace {
int* int_field(ModelConfig& c, const std::string& f) {
  if (f == "obs_dim") return &c.obs_dim;
  if (f == "act_dim") return &c.act_dim;
  if (f == "n_neighbors") return &c.n_neighbors;
  if (f == "d_model") return &c.d_model;
  if (f == "n_heads") return &c.n_heads;
  if (f == "head_dim") return &c.head_dim;
  if (f == "mlp_ratio") return &c.mlp_ratio;
  if (f == "n_spatial_layers") return &c.n_spatial_layers;
  if (f == "d_temporal") return &c.d_temporal;
  if (f == "n_temporal_layers") return &c.n_temporal_layers;
  if (f == "window") return &c.window;
  if (f == "head_hidden") return &c.head_hidden;
  return nullptr;
}
}  // namespace

const char* to_string(Encoder e) {
  switch (e) {
    case Encoder::DualT: return "dual_t";
    case Encoder::Mlp: return "mlp";
    case Encoder::NoSpatial: return "no_spatial";
    case Encoder::GruTemporal: return "gru_temporal";
  }
  return "?";
}
const char* to_string(TemporalMode m) { return m == TemporalMode::Window ? "window" : "causal"; }

Encoder encoder_from_string(const std::string& s) {
  if (s == "dual_t") return Encoder::DualT;
  if (s == "mlp") return Encoder::Mlp;
  if (s == "no_spatial") return Encoder::NoSpatial;
  if (s == "gru_temporal") return Encoder::GruTemporal;
  throw std::invalid_argument("model.encoder: unknown encoder '" + s + "' (dual_t | mlp | no_spatial | gru_temporal)");
}
TemporalMode temporal_mode_from_string(const std::string& s) {
  if (s == "window") return TemporalMode::Window;
  if (s == "causal") return TemporalMode::Causal;
  throw std::invalid_argument("model.temporal_mode: unknown mode '" + s + "' (window | causal)");
}

void ModelConfig::validate() const {
  ModelConfig c = *this;
  for (const char* f : kModelIntFields) {
    const int lo = std::string(f) == "n_neighbors" ? 0 : 1;  // a lone drone has no neighbours
    if (*int_field(c, f) < lo) throw std::invalid_argument(std::string("model.") + f + " must be >= " + std::to_string(lo));
  }
  if (window > 1024 || n_tokens() > 1024) throw std::invalid_argument("model.window and 1 + 3 n_agents must be <= 1024");
}

std::string ModelConfig::to_json() const {
  nlohmann::ordered_json j;
  ModelConfig c = *this;
  for (const char* f : kModelIntFields) j[f] = *int_field(c, f);
  j["encoder"] = to_string(encoder);
  j["temporal_mode"] = to_string(temporal_mode);
  j["residual"] = residual;
  return j.dump();
}

ModelConfig ModelConfig::from_json(const std::string& text) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const std::exception& e) {
    throw std::invalid_argument(std::string("model config JSON: ") + e.what());
  }
  ModelConfig c;
  try {
    for (const char* f : kModelIntFields) *int_field(c, f) = j.at(f).get<int>();
    c.encoder = encoder_from_string(j.at("encoder").get<std::string>());
    c.temporal_mode = temporal_mode_from_string(j.at("temporal_mode").get<std::string>());
    c.residual = j.at("residual").get<bool>();
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(std::string("model config JSON: ") + e.what());
  }
  c.validate();
  return c;
}

bool ModelConfig::operator==(const ModelConfig& o) const { return to_json() == o.to_json(); }

ModelConfig model_preset(const std::string& name) {
  ModelConfig c;
  if (name == "paper") {
    c.d_model = 149; c.n_heads = 6; c.head_dim = 25; c.mlp_ratio = 4; c.n_spatial_layers = 3;
    c.d_temporal = 149; c.n_temporal_layers = 3; c.window = 20; c.head_hidden = 149;
  } else if (name == "quick") {
    c.d_model = 64; c.n_heads = 4; c.head_dim = 16; c.mlp_ratio = 4; c.n_spatial_layers = 2;
    c.d_temporal = 64; c.n_temporal_layers = 2; c.window = 20; c.head_hidden = 64;
  } else if (name == "mcu") {
    c.d_model = 32; c.n_heads = 2; c.head_dim = 16; c.mlp_ratio = 2; c.n_spatial_layers = 2;
    c.d_temporal = 32; c.n_temporal_layers = 2; c.window = 20; c.head_hidden = 32;
  } else {
    throw std::invalid_argument("model.preset: unknown preset '" + name + "' (paper | quick | mcu)");
  }
  return c;
}

void set_model_field(ModelConfig& c, const std::string& field, const std::string& value) {
  if (int* p = int_field(c, field)) {
    std::size_t used = 0;
    int v = 0;
    try {
      v = std::stoi(value, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != value.size()) throw std::invalid_argument("model." + field + ": not an integer: '" + value + "'");
    *p = v;
  } else if (field == "encoder") {
    c.encoder = encoder_from_string(value);
  } else if (field == "temporal_mode") {
    c.temporal_mode = temporal_mode_from_string(value);
  } else if (field == "residual") {
    if (value == "true" || value == "on" || value == "1") c.residual = true;
    else if (value == "false" || value == "off" || value == "0") c.residual = false;
    else throw std::invalid_argument("model.residual: not a bool: '" + value + "'");
  } else {
    throw std::invalid_argument("model: unknown field '" + field + "'");
  }
}

}  // namespace dtppo::trainer
