// Calibration data for the fixed-point conversion: reading, writing and checking it.
#include <cmath>
#include <set>
#include <stdexcept>
#include <string>

#include "convert_internal.h"

namespace dtppo::formats {

using conv::shape_str;
using conv::validate_calib;

namespace {

std::vector<float> tensor_values(const Safetensors& f, const char* name, std::vector<std::int64_t> shape,
                                 const std::string& path) {
  const StTensor* t = f.find(name);
  if (t == nullptr) throw std::runtime_error(path + ": calibration file has no tensor '" + name + "'");
  if (t->shape != shape)
    throw std::runtime_error(path + ": calibration tensor '" + name + "' has shape " + shape_str(t->shape) +
                             ", expected " + shape_str(shape));
  return to_f32(*t);
}

}  // namespace

CalibData read_calib(const std::string& path, const ModelConfig& cfg) {
  const Safetensors f = read_safetensors(path);
  const StTensor* o = f.find("obs");
  if (o == nullptr || o->shape.size() != 3)
    throw std::runtime_error(path + ": calibration file needs obs [N, A, obs_dim]");
  CalibData d;
  d.n = static_cast<std::uint32_t>(o->shape[0]);
  d.agents = n_agents(cfg);
  d.obs_dim = cfg.obs_dim;
  const std::int64_t N = d.n, A = d.agents;
  d.obs = tensor_values(f, "obs", {N, A, cfg.obs_dim}, path);
  d.rel = tensor_values(f, "rel", {N, A, 6}, path);
  d.prev_action = tensor_values(f, "prev_action", {N, A, 4}, path);
  d.prev_reward = tensor_values(f, "prev_reward", {N, A}, path);
  d.exists = tensor_values(f, "exists", {N, A}, path);
  d.episode_start = tensor_values(f, "episode_start", {N}, path);
  if (d.n == 0 || d.episode_start[0] != 1.0f) throw std::runtime_error(path + ": episode_start[0] must be 1");
  return d;
}

Safetensors calib_to_safetensors(const CalibData& d) {
  Safetensors s;
  const std::int64_t N = d.n, A = d.agents;
  s.tensors.push_back(tensor_f32("obs", {N, A, d.obs_dim}, d.obs.data()));
  s.tensors.push_back(tensor_f32("rel", {N, A, 6}, d.rel.data()));
  s.tensors.push_back(tensor_f32("prev_action", {N, A, 4}, d.prev_action.data()));
  s.tensors.push_back(tensor_f32("prev_reward", {N, A}, d.prev_reward.data()));
  s.tensors.push_back(tensor_f32("exists", {N, A}, d.exists.data()));
  s.tensors.push_back(tensor_f32("episode_start", {N}, d.episode_start.data()));
  return s;
}

namespace conv {

// Calibration inputs must be able to describe real flights: finite, of plausible magnitude (the sim's
// arena is at most tens of metres, actions are in [-1, 1], a step's reward is a few units), 0/1 flags,
// and not one observation repeated (the fixed-point ranges would then describe nothing that flies).
void validate_calib(const CalibData& d) {
  auto check = [](const std::vector<float>& v, const char* name, double bound) {
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (!std::isfinite(v[i]))
        throw std::runtime_error(std::string("calibration data: ") + name + " has a non-finite value at " +
                                 std::to_string(i));
      if (std::fabs(static_cast<double>(v[i])) > bound)
        throw std::runtime_error(std::string("calibration data: ") + name + " has " + std::to_string(v[i]) +
                                 " at " + std::to_string(i) +
                                 ", beyond any flight (|x| <= " + std::to_string(bound) + ")");
    }
  };
  check(d.obs, "obs", 1e4);
  check(d.rel, "rel", 1e4);
  check(d.prev_action, "prev_action", 10.0);
  check(d.prev_reward, "prev_reward", 1e3);
  for (float x : d.exists)
    if (x != 0.0f && x != 1.0f) throw std::runtime_error("calibration data: exists must be 0 or 1");
  for (float x : d.episode_start)
    if (x != 0.0f && x != 1.0f) throw std::runtime_error("calibration data: episode_start must be 0 or 1");
  const std::size_t row = static_cast<std::size_t>(d.agents) * d.obs_dim;
  bool varies = false;
  for (std::size_t t = 1; t < d.n && !varies; ++t)
    varies = !std::equal(d.obs.begin(), d.obs.begin() + static_cast<std::ptrdiff_t>(row),
                         d.obs.begin() + static_cast<std::ptrdiff_t>(t * row));
  if (!varies)
    throw std::runtime_error(
        "calibration data: all " + std::to_string(d.n) +
        " decisions have the same observation; record real flights (dtppo eval --record-calib)");
}

}  // namespace conv

}  // namespace dtppo::formats
