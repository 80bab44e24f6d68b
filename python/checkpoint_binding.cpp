// Checkpoints, model configs and the converter from Python: trainer::load_checkpoint (validation, its
// messages) + the raw safetensors tensors as numpy arrays; trainer::save_checkpoint from numpy arrays
// named and shaped as the trainer's parameter table (so a model trained elsewhere, e.g. in PyTorch, becomes
// a checkpoint `dtppo convert` takes); formats::convert_checkpoint as `dtppo convert` calls it.
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <set>

#include "bindings.h"
#include "command.h"
#include "config_glue.h"
#include "convert.h"
#include "dtppo/formats/host/atomic_file.h"
#include "dtppo/formats/tensor_names.h"
#include "file_guard.h"
#include "model/checkpoint.h"
#include "policy_contract.h"
#include "safetensors/safetensors.h"
#include "sim_config.h"

namespace dtppo::python {
namespace {

namespace st = dtppo::formats;

py::array tensor_to_numpy(const st::StTensor& t) {
  py::dtype dt("float32");
  switch (t.dtype) {
    case st::StDtype::F32: dt = py::dtype("float32"); break;
    case st::StDtype::F64: dt = py::dtype("float64"); break;
    case st::StDtype::I8: dt = py::dtype("int8"); break;
    case st::StDtype::I16: dt = py::dtype("int16"); break;
    case st::StDtype::I32: dt = py::dtype("int32"); break;
    case st::StDtype::I64: dt = py::dtype("int64"); break;
    case st::StDtype::U8: dt = py::dtype("uint8"); break;
  }
  std::vector<py::ssize_t> shape(t.shape.begin(), t.shape.end());
  py::array a(dt, shape);
  std::memcpy(a.mutable_data(), t.data.data(), t.data.size());  // little-endian host (x86-64, aarch64)
  return a;
}

// {"tensors": {name: array}, "metadata": {key: str}, "checksummed": bool}; the Python side parses the JSON.
py::dict load_checkpoint(const std::string& path) {
  const trainer::Checkpoint ck = trainer::load_checkpoint(path);  // the trainer's checks and messages
  const st::Safetensors f = st::read_safetensors(path);
  py::dict tensors;
  for (const auto& t : f.tensors) tensors[py::str(t.name)] = tensor_to_numpy(t);
  py::dict meta;
  for (const auto& kv : f.metadata) meta[py::str(kv.first)] = py::str(kv.second);
  py::dict out;
  out["tensors"] = tensors;
  out["metadata"] = meta;
  out["checksummed"] = ck.checksummed;
  out["has_optimizer"] = ck.has_optimizer;
  return out;
}

std::string shape_text(const std::vector<std::int64_t>& s) {
  std::string o = "(";
  for (size_t i = 0; i < s.size(); ++i) o += (i ? ", " : "") + std::to_string(s[i]);
  return o + (s.size() == 1 ? ",)" : ")");
}

// Copies `arr` (any real dtype, exactly `shape`) into dst as float32.
void take(const std::string& name, const py::handle& obj, const std::vector<std::int64_t>& shape,
          float* dst) {
  py::array in = py::array::ensure(obj);
  if (!in || (in.dtype().kind() != 'f' && in.dtype().kind() != 'i'))
    throw py::type_error("tensor '" + name + "' must be a float array");
  std::vector<std::int64_t> got(in.shape(), in.shape() + in.ndim());
  if (got != shape)
    throw py::value_error("tensor '" + name + "' has shape " + shape_text(got) + ", the model needs " +
                          shape_text(shape));
  const auto a = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(in);
  for (py::ssize_t i = 0; i < a.size(); ++i)
    if (!std::isfinite(a.data()[i])) throw py::value_error("tensor '" + name + "' is not finite");
  std::copy(a.data(), a.data() + a.size(), dst);
}

void save_checkpoint(const std::string& path, const py::dict& tensors, const std::string& model_json,
                     double decision_hz, double speed_limit, const std::string& action_mapping,
                     const std::string& config_json, const std::map<std::string, std::string>& extra) {
  const trainer::ModelConfig cfg = trainer::ModelConfig::from_json(model_json);
  cfg.validate();
  sim::ActionMapping am{};
  if (!sim::parse_action_mapping(action_mapping, &am))
    throw std::invalid_argument("action_mapping must be 'velocity_aviary' or 'per_axis', got '" +
                                action_mapping + "'");
  if (!(std::isfinite(decision_hz) && decision_hz > 0) || !(std::isfinite(speed_limit) && speed_limit > 0))
    throw std::invalid_argument("decision_hz and speed_limit must be positive");
  trainer::Model<float> m(cfg);
  std::set<std::string> used;
  auto get = [&](const std::string& name) -> py::handle {
    if (!tensors.contains(name)) throw py::value_error("missing tensor '" + name + "'");
    used.insert(name);
    return tensors[py::str(name)];
  };
  for (const auto& e : m.table().entries()) take(e.name, get(e.name), e.shape, m.params.data() + e.offset);
  const std::int64_t F = cfg.feat_dim();
  take(dtppo::formats::tn::kNormMean, get(dtppo::formats::tn::kNormMean), {F}, m.norm_mean.data());
  take(dtppo::formats::tn::kNormVar, get(dtppo::formats::tn::kNormVar), {F}, m.norm_var.data());
  for (auto v : m.norm_var)
    if (v < 0) throw py::value_error("tensor 'norm.var' has a negative entry");
  for (const auto& kv : tensors) {
    const std::string name = py::str(kv.first);
    if (used.count(name) == 0)
      throw py::value_error("unexpected tensor '" + name + "' (not part of this model variant)");
  }
  trainer::CheckpointMeta meta;
  meta.decision_hz = decision_hz;
  meta.speed_limit = speed_limit;
  meta.action_mapping = action_mapping;
  meta.config_json = config_json;
  meta.extra = extra;
  trainer::save_checkpoint(path, m, nullptr, nullptr, meta);
}

// The tensors a model config has, in the trainer's table order: [(name, shape)], normaliser last.
std::vector<std::pair<std::string, std::vector<std::int64_t>>> model_tensors(const std::string& model_json) {
  const trainer::ModelConfig cfg = trainer::ModelConfig::from_json(model_json);
  cfg.validate();
  const trainer::ParamTable t(cfg);
  std::vector<std::pair<std::string, std::vector<std::int64_t>>> out;
  for (const auto& e : t.entries()) out.emplace_back(e.name, e.shape);
  out.emplace_back(dtppo::formats::tn::kNormMean, std::vector<std::int64_t>{cfg.feat_dim()});
  out.emplace_back(dtppo::formats::tn::kNormVar, std::vector<std::int64_t>{cfg.feat_dim()});
  return out;
}

// What `dtppo convert CHECKPOINT -o OUTPUT [--dtype] [--calib] [--weights] [--budget]
// [--allow-over-budget]` does for --emit blob (tools/cli/cmd_convert.cpp), with its checks and messages.
py::dict convert(const std::string& input, const std::string& output, const std::string& dtype,
                 const std::string& calib, const std::string& weights, double budget,
                 bool allow_over_budget) {
  if (dtype != "f32" && dtype != "fixed") throw cli::UsageError("--dtype: " + dtype + " not in {f32,fixed}");
  if (weights != "auto" && weights != "i8" && weights != "i16")
    throw cli::UsageError("--weights: " + weights + " not in {auto,i8,i16}");
  if (!(std::isfinite(budget) && budget > 0 && budget <= 2))
    throw cli::UsageError("--budget must be a max action error in (0, 2], got " + std::to_string(budget));
  if (dtype == "f32" && allow_over_budget)
    throw cli::UsageError("--allow-over-budget is only used with --dtype fixed");
  cli::refuse_overwriting_input("--output", output, {input, calib});
  st::Safetensors ck;
  try {
    ck = st::read_safetensors(input);
  } catch (const std::runtime_error& e) {
    throw cli::UsageError(e.what());
  }
  if (dtype == "f32" && !calib.empty()) throw cli::UsageError("--calib is only used with --dtype fixed");
  st::ConvertOptions opt;
  opt.dtype = dtype;
  opt.calib_path = calib;
  opt.weights = weights;
  opt.weight_budget = budget;
  opt.allow_over_budget = allow_over_budget;
  st::ConvertResult r;
  {
    py::gil_scoped_release nogil;
    try {
      r = st::convert_checkpoint(ck, opt);
    } catch (const std::runtime_error& e) {
      throw cli::UsageError(input + ": " + e.what());
    }
  }
  st::write_file_atomic(output, r.blob.data(), r.blob.size());
  py::dict d;
  d["path"] = output;
  d["bytes"] = r.blob.size();
  d["arena_bytes"] = st::load_u32(r.blob.data() + 32);
  d["checksummed"] = ck.has_checksum;
  d["ignored"] = r.ignored;
  d["int16_weights"] = r.int16_weights;
  d["action_max_err"] = r.action_max_err;
  d["action_mean_err"] = r.action_mean_err;
  d["report"] = r.report;
  return d;
}

// `dtppo eval BLOB --config ...`'s contract check: the blob against the sim the config builds.
void check_blob_contract(const std::string& blob_path, const std::vector<std::string>& files,
                         const std::vector<std::string>& overrides) {
  const config::Config cfg = resolve_config(files, overrides);
  const sim::SimDef def = cli::sim_def_from_config(cfg);
  std::ifstream f(blob_path, std::ios::binary);
  if (!f) throw std::invalid_argument(blob_path + ": cannot open the policy blob");
  const std::vector<std::uint8_t> blob((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  cli::check_blob_contract(blob, def, blob_path);
}

}  // namespace

void bind_checkpoint(py::module_& m) {
  m.def("load_checkpoint", &load_checkpoint, py::arg("path"));
  m.def("save_checkpoint", &save_checkpoint, py::arg("path"), py::arg("tensors"), py::arg("model_json"),
        py::arg("decision_hz"), py::arg("speed_limit"), py::arg("action_mapping"),
        py::arg("config_json") = "", py::arg("extra") = std::map<std::string, std::string>{});
  m.def("model_tensors", &model_tensors, py::arg("model_json"));
  m.def(
      "model_preset", [](const std::string& name) { return trainer::model_preset(name).to_json(); },
      py::arg("name"));
  m.def("model_config_json", [](const std::string& json) {
    const trainer::ModelConfig c = trainer::ModelConfig::from_json(json);
    c.validate();
    return c.to_json();
  });
  m.def("convert", &convert, py::arg("checkpoint"), py::arg("output"), py::arg("dtype") = "f32",
        py::arg("calib") = "", py::arg("weights") = "auto", py::arg("budget") = 0.01,
        py::arg("allow_over_budget") = false);
  m.def("check_blob_contract", &check_blob_contract, py::arg("blob_path"), py::arg("config_files"),
        py::arg("overrides"));
  m.def("resolved_config_yaml",
        [](const std::vector<std::string>& files, const std::vector<std::string>& overrides) {
          return resolve_config(files, overrides).to_yaml();
        });
}

}  // namespace dtppo::python
