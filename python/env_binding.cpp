// dtppo._core.BatchedEnv: sim::BatchedEnv built from a config exactly as `dtppo train` builds it (the
// CLI's config loader and sim_def_from_config / map_from_config), stepped from numpy arrays. Outputs are
// read-only numpy views of the env's own buffers (no copy; the next step overwrites them). The env lives
// in a shared state the views keep alive, so close() never leaves a view dangling.
#include <pybind11/stl.h>

#include <mutex>
#include <optional>

#include "bindings.h"
#include "config_glue.h"
#include "sim/batched_env.h"
#include "sim/observation_layout.h"
#include "sim/thread_pool.h"

namespace dtppo::python {
namespace {

struct EnvState {
  EnvState(EnvDefs d, std::string yaml, std::string json, int threads, bool auto_reset)
      : defs(std::move(d)),
        config_yaml(std::move(yaml)),
        config_json(std::move(json)),
        env(defs.sim, defs.maps, auto_reset),
        pool(threads),
        ended(static_cast<size_t>(env.num_envs()), 0) {}
  EnvDefs defs;
  std::string config_yaml, config_json;
  sim::BatchedEnv env;
  sim::ThreadPool pool;
  std::vector<std::uint8_t> ended;  // per env: its episode ended in the last step (0/1)
  std::mutex mu;                    // one step / reset at a time (the GIL is released while the env steps)
};

class PyBatchedEnv {
 public:
  PyBatchedEnv(const std::vector<std::string>& files, const std::vector<std::string>& overrides,
               const std::vector<std::string>& maps, int threads, bool auto_reset) {
    if (threads < 1 || threads > 256)
      throw std::invalid_argument("threads must be in [1, 256], got " + std::to_string(threads));
    const config::Config cfg = resolve_config(files, overrides);
    EnvDefs defs = env_defs_from_config(cfg, maps);
    const int n = defs.maps.front().drones;
    for (const auto& md : defs.maps)
      if (md.drones != n) throw std::invalid_argument("every map of the env must have the same drone count");
    auto st = std::make_shared<EnvState>(std::move(defs), cfg.to_yaml(), cfg.to_json(), threads, auto_reset);
    const sim::BatchedEnv& e = st->env;
    const py::ssize_t B = e.num_envs(), N = n;
    features_ = owned_view(st, e.features(), {B, N, e.feature_dim()});
    final_features_ = owned_view(st, e.final_features(), {B, N, e.feature_dim()});
    obs_ = owned_view(st, e.obs(), {B, N, e.obs_dim()});
    rewards_ = owned_view(st, e.rewards(), {B, N});
    const py::dtype b8("bool");  // the env's 0/1 bytes, seen as numpy bools
    terminated_ = owned_view(st, e.terminated(), {B, N}, b8);
    truncated_ = owned_view(st, e.truncated(), {B, N}, b8);
    collided_ = owned_view(st, e.collided(), {B, N}, b8);
    ended_ = owned_view(st, st->ended.data(), {B}, b8);
    drones_ = static_cast<int>(N);
    state_ = std::move(st);
  }

  EnvState& st() const {
    if (!state_) throw std::runtime_error("the env is closed");
    return *state_;
  }
  // Drops the env (the views handed out earlier keep their memory and last values).
  void close() {
    state_.reset();
    features_ = final_features_ = obs_ = rewards_ = terminated_ = truncated_ = collided_ = ended_ =
        py::array();
  }
  bool closed() const { return !state_; }

  void reset(std::optional<std::uint64_t> seed) {
    EnvState& s = st();
    const std::shared_ptr<EnvState> keep = state_;
    std::unique_lock<std::mutex> lock(s.mu, std::try_to_lock);
    if (!lock.owns_lock()) throw std::runtime_error("the env is being stepped by another thread");
    if (seed) {
      // Episode streams: seed 0 gives env b stream b (what `dtppo train` uses), other seeds other streams.
      std::vector<std::uint64_t> ids;
      for (int b = 0; b < s.env.num_envs(); ++b)
        ids.push_back(*seed * 1000003ull + static_cast<std::uint64_t>(b));
      s.env.set_stream_ids(std::move(ids));
    }
    {
      py::gil_scoped_release nogil;
      s.env.reset(&s.pool);
    }
    std::fill(s.ended.begin(), s.ended.end(), 0);
  }

  void step(const py::handle& actions) {
    EnvState& s = st();
    const std::shared_ptr<EnvState> keep = state_;
    py::ssize_t rows = 0;
    auto a = finite_rows(actions, sim::kActionDim, "actions", &rows);
    const py::ssize_t total = s.env.total_drones();
    const bool batched = a.ndim() == 3 && a.shape(0) == s.env.num_envs() && a.shape(1) == drones_;
    const bool flat = a.ndim() == 2 && a.shape(0) == total;
    if (!batched && !flat)
      throw py::value_error("actions must have shape (" + std::to_string(s.env.num_envs()) + ", " +
                            std::to_string(drones_) + ", 4) or (" + std::to_string(total) + ", 4), got " +
                            std::string(py::str(py::tuple(py::array(a).attr("shape")))));
    std::unique_lock<std::mutex> lock(s.mu, std::try_to_lock);
    if (!lock.owns_lock()) throw std::runtime_error("the env is being stepped by another thread");
    {
      py::gil_scoped_release nogil;
      s.env.step(a.data(), &s.pool);
    }
    for (int b = 0; b < s.env.num_envs(); ++b)
      s.ended[static_cast<size_t>(b)] = s.env.episode_ended(b) ? 1 : 0;
  }

  py::dict episode_metrics(int b) const {
    EnvState& s = st();
    if (b < 0 || b >= s.env.num_envs())
      throw py::index_error("env " + std::to_string(b) + " out of range [0, " +
                            std::to_string(s.env.num_envs()) + ")");
    const sim::EpisodeMetrics& m = s.env.episode_metrics(b);
    py::dict d;
    d["drones"] = m.drones;
    d["steps"] = m.steps;
    d["truncated"] = m.truncated;
    d["mean_r_trans"] = m.mean_r_trans;
    d["mean_abs_r_col"] = m.mean_abs_r_col;
    d["mean_r_free"] = m.mean_r_free;
    d["mean_reward"] = m.mean_reward;
    d["success_rate"] = m.success_rate;
    d["collision_free_success_rate"] = m.collision_free_success_rate;
    d["crash_rate"] = m.crash_rate;
    d["crash_drone_rate"] = m.crash_drone_rate;
    d["timeout_rate"] = m.timeout_rate;
    d["mean_time_to_goal"] = m.mean_time_to_goal;
    d["mean_collision_steps"] = m.mean_collision_steps;
    return d;
  }

  // Views (the same objects every call: they follow the env's buffers).
  py::array features() const { return (void)st(), features_; }
  py::array final_features() const { return (void)st(), final_features_; }
  py::array obs() const { return (void)st(), obs_; }
  py::array rewards() const { return (void)st(), rewards_; }
  py::array terminated() const { return (void)st(), terminated_; }
  py::array truncated() const { return (void)st(), truncated_; }
  py::array collided() const { return (void)st(), collided_; }
  py::array episode_ended() const { return (void)st(), ended_; }
  int drones() const { return drones_; }

 private:
  std::shared_ptr<EnvState> state_;
  py::array features_, final_features_, obs_, rewards_, terminated_, truncated_, collided_, ended_;
  int drones_ = 0;
};

}  // namespace

void bind_env(py::module_& m) {
  py::class_<PyBatchedEnv>(
      m, "BatchedEnv",
      "sim::BatchedEnv from a config (YAML files + key=value overrides), as dtppo train builds it")
      .def(py::init<const std::vector<std::string>&, const std::vector<std::string>&,
                    const std::vector<std::string>&, int, bool>(),
           py::arg("config_files"), py::arg("overrides"), py::arg("maps"), py::arg("threads") = 1,
           py::arg("auto_reset") = true)
      .def("reset", &PyBatchedEnv::reset, py::arg("seed") = py::none())
      .def("step", &PyBatchedEnv::step, py::arg("actions"))
      .def("episode_metrics", &PyBatchedEnv::episode_metrics, py::arg("env"))
      .def("close", &PyBatchedEnv::close)
      .def_property_readonly("closed", &PyBatchedEnv::closed)
      .def_property_readonly("features", &PyBatchedEnv::features)
      .def_property_readonly("final_features", &PyBatchedEnv::final_features)
      .def_property_readonly("obs", &PyBatchedEnv::obs)
      .def_property_readonly("rewards", &PyBatchedEnv::rewards)
      .def_property_readonly("terminated", &PyBatchedEnv::terminated)
      .def_property_readonly("truncated", &PyBatchedEnv::truncated)
      .def_property_readonly("collided", &PyBatchedEnv::collided)
      .def_property_readonly("episode_ended", &PyBatchedEnv::episode_ended)
      .def_property_readonly("num_envs", [](const PyBatchedEnv& e) { return e.st().env.num_envs(); })
      .def_property_readonly("drones", &PyBatchedEnv::drones)
      .def_property_readonly("obs_dim", [](const PyBatchedEnv& e) { return e.st().env.obs_dim(); })
      .def_property_readonly("feature_dim", [](const PyBatchedEnv& e) { return e.st().env.feature_dim(); })
      .def_property_readonly("map_names", [](const PyBatchedEnv& e) { return e.st().defs.map_names; })
      .def_property_readonly("config_yaml", [](const PyBatchedEnv& e) { return e.st().config_yaml; })
      .def_property_readonly("config_json", [](const PyBatchedEnv& e) { return e.st().config_json; })
      .def_property_readonly("decision_hz",
                             [](const PyBatchedEnv& e) { return e.st().defs.sim.flight.rates.decision_hz; })
      .def_property_readonly("speed_limit",
                             [](const PyBatchedEnv& e) { return e.st().defs.sim.flight.speed_limit; })
      .def_property_readonly(
          "action_mapping",
          [](const PyBatchedEnv& e) {
            return std::string(sim::action_mapping_name(e.st().defs.sim.flight.action_mapping));
          })
      .def_property_readonly("max_decision_steps",
                             [](const PyBatchedEnv& e) { return e.st().defs.sim.max_decision_steps(); })
      .def_property_readonly("threads", [](const PyBatchedEnv& e) { return e.st().pool.threads(); })
      .def("state_hash", [](const PyBatchedEnv& e) { return e.st().env.state_hash(); });
  m.attr("ACTION_DIM") = sim::kActionDim;
  m.attr("NEIGHBOURS") = sim::kNeighbours;
  m.attr("OBS_LAYOUT_VERSION") = sim::kObsLayoutVersion;
}

}  // namespace dtppo::python
