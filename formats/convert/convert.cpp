#include "convert.h"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <set>
#include <sstream>
#include <stdexcept>

#include "dtppo/dtppo_rt.h"
#include "dtppo/formats/host/blob_writer.h"
#include "dtppo/formats/tensors.h"

namespace dtppo::formats {

namespace {

std::string shape_str(const std::vector<std::int64_t>& s) {
  std::string r = "[";
  for (std::size_t i = 0; i < s.size(); ++i) r += (i ? ", " : "") + std::to_string(s[i]);
  return r + "]";
}

std::string spec_shape_str(const TensorSpec& s) {
  return shape_str(std::vector<std::int64_t>(s.shape, s.shape + s.ndim));
}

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

}  // namespace

ConvertResult convert_checkpoint(const Safetensors& ck, const ConvertOptions& opt) {
  if (opt.dtype == "fixed")
    throw std::runtime_error(
        "--dtype fixed: the fixed-point path is not implemented in this version (blob format 1 is float32 "
        "only)");
  if (opt.dtype != "f32") throw std::runtime_error("--dtype must be f32 or fixed, not '" + opt.dtype + "'");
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
  r.bundle =
      BlobBundle{static_cast<std::uint32_t>(layout), static_cast<std::uint32_t>(std::lround(hz * 1000.0)),
                 static_cast<float>(speed), 1.0f};
  if (r.config.act_dim != DTPPO_RT_ACT_DIM)
    throw std::runtime_error("checkpoint: act_dim " + std::to_string(r.config.act_dim) +
                             " (the runtime serves 4-D actions)");

  BlobContents bc;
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
    if (std::string(s.name) == "norm.var")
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
  return r;
}

CArray emit_c_array(const std::vector<std::uint8_t>& blob, const std::string& sym,
                    const std::string& header_name, std::uint32_t arena_bytes) {
  for (char c : sym)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_'))
      throw std::runtime_error("--name: '" + sym + "' is not a C identifier");
  if (sym.empty() || std::isdigit(static_cast<unsigned char>(sym[0])))
    throw std::runtime_error("--name: '" + sym + "' is not a C identifier");
  std::string upper;
  for (char c : sym) upper += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  CArray out;
  std::ostringstream h;
  h << "/* Generated by `dtppo convert --emit c`: a DTPPO runtime blob (formats/SPEC.md). */\n"
    << "#ifndef " << upper << "_H\n#define " << upper << "_H\n\n#include <stddef.h>\n\n"
    << "#define " << upper << "_LEN " << blob.size() << "u\n"
    << "#define " << upper << "_ARENA_BYTES " << arena_bytes
    << "u /* dtppo_rt_init needs this much arena */\n\n"
    << "#ifdef __cplusplus\nextern \"C\" {\n#endif\n"
    << "extern const unsigned char " << sym << "[" << upper << "_LEN];\n"
    << "extern const size_t " << sym << "_len;\n"
    << "#ifdef __cplusplus\n}\n#endif\n\n#endif\n";
  out.header = h.str();
  std::string s;
  s.reserve(blob.size() * 6 + 512);
  s += "/* Generated by `dtppo convert --emit c`. 16-byte aligned, const: it stays in flash. */\n";
  s += "#include \"" + header_name + "\"\n\n";
  s += "#if defined(__cplusplus)\n#define DTPPO_ALIGN16 alignas(16)\n#else\n#define DTPPO_ALIGN16 "
       "_Alignas(16)\n#endif\n\n";
  s += "DTPPO_ALIGN16 const unsigned char " + sym + "[" + upper + "_LEN] = {\n";
  char buf[8];
  for (std::size_t i = 0; i < blob.size(); ++i) {
    std::snprintf(buf, sizeof buf, "0x%02x,", blob[i]);
    s += (i % 16 == 0 ? "  " : "");
    s += buf;
    s += (i % 16 == 15 || i + 1 == blob.size()) ? "\n" : "";
  }
  s += "};\nconst size_t " + sym + "_len = " + upper + "_LEN;\n";
  out.source = std::move(s);
  return out;
}

namespace {

void describe_config(std::ostringstream& o, const ModelConfig& c) {
  o << "model: encoder " << encoder_name(c.encoder) << ", temporal_mode "
    << temporal_mode_name(c.temporal_mode) << ", residual " << (c.residual ? "on" : "off") << "\n"
    << "  obs_dim " << c.obs_dim << ", act_dim " << c.act_dim << ", n_neighbors " << c.n_neighbors
    << ", d_model " << c.d_model << ", n_heads " << c.n_heads << " x head_dim " << c.head_dim
    << ", mlp_ratio " << c.mlp_ratio << "\n  n_spatial_layers " << c.n_spatial_layers << ", d_temporal "
    << c.d_temporal << ", n_temporal_layers " << c.n_temporal_layers << ", window " << c.window
    << ", head_hidden " << c.head_hidden << "\n";
}

}  // namespace

std::string describe_blob(const std::uint8_t* bytes, std::size_t size) {
  AlignedBlob a = aligned_copy(bytes, size);
  BlobView v;
  const int rc = v.open(a.data(), a.size);
  if (rc != DTPPO_FMT_OK) throw std::runtime_error(dtppo_fmt_strerror(rc));
  std::ostringstream o;
  o << "DTPPO runtime blob, format version " << DTPPO_BLOB_VERSION << ", " << v.total_bytes()
    << " bytes, crc32 0x" << std::hex << v.crc() << std::dec << ", flags " << v.flags() << " (float32)\n";
  describe_config(o, v.config());
  const auto& b = v.bundle();
  o << "bundle: obs_layout_version " << b.obs_layout_version << ", decision rate " << b.decision_mhz / 1000.0
    << " Hz, speed_limit " << b.speed_limit << " m/s, action clip +-" << b.action_clip << "\n";
  o << "arena: " << v.arena_bytes() << " bytes stated by the blob, "
    << dtppo_rt_arena_bytes_for_config(&v.config()) << " bytes needed by this runtime\n";
  o << "tensors: " << v.tensor_count() << "\n";
  std::uint64_t params = 0;
  for (std::uint32_t i = 0; i < v.tensor_count(); ++i) {
    BlobTensor t{};
    v.tensor(i, &t);
    std::vector<std::int64_t> shape(t.shape, t.shape + t.ndim);
    char line[160];
    std::snprintf(line, sizeof line, "  %-22s f32 %-12s %9u bytes at %u\n", t.name, shape_str(shape).c_str(),
                  t.bytes, static_cast<unsigned>(static_cast<const std::uint8_t*>(t.data) - a.data()));
    o << line;
    params += t.bytes / 4u;
  }
  o << "parameters: " << params << "\n";
  return o.str();
}

std::string describe_checkpoint(const Safetensors& ck) {
  std::ostringstream o;
  o << "safetensors checkpoint, " << ck.tensors.size() << " tensors\n";
  for (const auto& [k, val] : ck.metadata)
    o << "  metadata " << k << ": " << (val.size() > 200 ? val.substr(0, 200) + "..." : val) << "\n";
  std::uint64_t total = 0;
  for (const auto& t : ck.tensors) {
    char line[200];
    std::snprintf(line, sizeof line, "  %-26s %-4s %-14s %10zu bytes\n", t.name.c_str(), dtype_name(t.dtype),
                  shape_str(t.shape).c_str(), t.data.size());
    o << line;
    total += t.data.size();
  }
  o << "data: " << total << " bytes\n";
  auto it = ck.metadata.find(kMetaModel);
  if (it != ck.metadata.end()) {
    try {
      const ModelConfig c = config_from_json(it->second);
      describe_config(o, c);
      o << "blob tensors: " << tensor_count(c)
        << ", runtime arena for this config: " << dtppo_rt_arena_bytes_for_config(&c) << " bytes\n";
    } catch (const std::exception& e) {
      o << "model metadata: " << e.what() << "\n";
    }
  }
  return o.str();
}

}  // namespace dtppo::formats
