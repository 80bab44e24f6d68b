// dtppo._core.Policy: a runtime blob (f32 or fixed point) flown through policy::RuntimePolicy, the same
// fleet of runtime contexts `dtppo eval` flies: one context per drone, stepped from the sim's feature rows.
#include <pybind11/stl.h>

#include <fstream>
#include <iterator>
#include <mutex>

#include "bindings.h"
#include "dtppo/formats/blob.h"
#include "dtppo/formats/host/blob_writer.h"
#include "policy/runtime_policy.h"
#include "sim/observation_layout.h"

namespace dtppo::python {
namespace {

std::vector<std::uint8_t> read_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::invalid_argument(path + ": cannot open the policy blob");
  return std::vector<std::uint8_t>((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

class PyPolicy {
 public:
  PyPolicy(const std::string& path, int drones) {
    if (drones < 1 || drones > 100000)
      throw std::invalid_argument("drones must be in [1, 100000], got " + std::to_string(drones));
    std::vector<std::uint8_t> blob = read_bytes(path);
    const formats::AlignedBlob a = formats::aligned_copy(blob.data(), blob.size());
    formats::BlobView v;
    if (const int rc = v.open(a.data(), a.size); rc != DTPPO_FMT_OK)
      throw std::invalid_argument(path + ": not a valid policy blob: " + dtppo_fmt_strerror(rc));
    bundle_ = v.bundle();
    obs_dim_ = static_cast<int>(v.config().obs_dim);
    n_agents_ = 1 + static_cast<int>(v.config().n_neighbors);
    fixed_ = v.fixed();
    try {
      policy_ = std::make_unique<policy::RuntimePolicy>(std::move(blob), drones, v.config().obs_dim,
                                                        bundle_.decision_mhz / 1000.0);
    } catch (const std::runtime_error& e) {
      throw std::invalid_argument(path + ": " + e.what());
    }
  }

  int feature_dim() const { return n_agents_ * formats::slot_dim_for(obs_dim_); }

  // features: (feature_dim,) for drone 0 of a one-drone policy, or (drones, feature_dim) / (B, N,
  // feature_dim) with B*N = drones. Returns float32 actions of the same leading shape.
  py::array_t<float> step(const py::handle& features) {
    py::ssize_t rows = 0;
    auto f = finite_rows(features, feature_dim(), "features", &rows);
    if (rows != policy_->drones() && !(f.ndim() == 1 && policy_->drones() == 1))
      throw py::value_error("features must hold one row per drone of the policy (" +
                            std::to_string(policy_->drones()) + "), got " + std::to_string(rows));
    std::vector<py::ssize_t> shape(f.shape(), f.shape() + f.ndim());
    shape.back() = sim::kActionDim;
    py::array_t<float> out(shape);
    float* o = out.mutable_data();
    int bad = -1, rc_bad = DTPPO_RT_OK;
    const auto lock = exclusive();
    {
      py::gil_scoped_release nogil;
      for (int d = 0; d < policy_->drones(); ++d) {
        const int rc = policy_->step(
            d, f.data() + static_cast<size_t>(d) * static_cast<size_t>(feature_dim()), o + 4 * d);
        if (rc != DTPPO_RT_OK && bad < 0) bad = d, rc_bad = rc;
      }
    }
    if (bad >= 0)
      throw std::runtime_error("drone " + std::to_string(bad) + ": " + dtppo_rt_strerror(rc_bad) +
                               " (its action is the runtime's safe action)");
    return out;
  }

  py::array_t<float> step_drone(int drone, const py::handle& features) {
    check_drone(drone);
    py::ssize_t rows = 0;
    auto f = finite_rows(features, feature_dim(), "features", &rows);
    if (rows != 1) throw py::value_error("step_drone takes one feature row, got " + std::to_string(rows));
    py::array_t<float> out(sim::kActionDim);
    const auto lock = exclusive();
    const int rc = policy_->step(drone, f.data(), out.mutable_data());
    if (rc != DTPPO_RT_OK)
      throw std::runtime_error("drone " + std::to_string(drone) + ": " + dtppo_rt_strerror(rc));
    return out;
  }

  void reset(const py::object& drones) {
    const auto lock = exclusive();
    if (drones.is_none()) {
      for (int d = 0; d < policy_->drones(); ++d) policy_->reset(d);
      return;
    }
    if (py::isinstance<py::int_>(drones)) {
      const int d = drones.cast<int>();
      check_drone(d);
      policy_->reset(d);
      return;
    }
    const auto a = py::array::ensure(drones);
    if (a && a.dtype().kind() == 'b') {  // a mask, one entry per drone
      const auto m = py::array_t<bool, py::array::c_style | py::array::forcecast>::ensure(a);
      if (m.size() != policy_->drones())
        throw py::value_error("a reset mask needs one entry per drone (" + std::to_string(policy_->drones()) +
                              "), got " + std::to_string(m.size()));
      for (int d = 0; d < policy_->drones(); ++d)
        if (m.data()[d]) policy_->reset(d);
      return;
    }
    for (const auto& h : drones) {
      const int d = h.cast<int>();
      check_drone(d);
      policy_->reset(d);
    }
  }

  int drones() const { return policy_->drones(); }
  int obs_dim() const { return obs_dim_; }
  bool fixed() const { return fixed_; }
  double decision_hz() const { return bundle_.decision_mhz / 1000.0; }
  double speed_limit() const { return bundle_.speed_limit; }
  std::string action_mapping() const { return bundle_.action_mapping == 0 ? "velocity_aviary" : "per_axis"; }
  std::size_t arena_bytes() const { return policy_->arena_bytes(); }

 private:
  // Never waits (a waiting thread would hold the GIL the stepping thread needs back).
  std::unique_lock<std::mutex> exclusive() {
    std::unique_lock<std::mutex> lock(mu_, std::try_to_lock);
    if (!lock.owns_lock()) throw std::runtime_error("the policy is being stepped by another thread");
    return lock;
  }
  void check_drone(int d) const {
    if (d < 0 || d >= policy_->drones())
      throw py::index_error("drone " + std::to_string(d) + " out of range [0, " +
                            std::to_string(policy_->drones()) + ")");
  }

  std::unique_ptr<policy::RuntimePolicy> policy_;
  formats::BlobBundle bundle_{};
  int obs_dim_ = 0, n_agents_ = 0;
  bool fixed_ = false;
  std::mutex mu_;  // one step at a time (the GIL is released while the runtime steps)
};

}  // namespace

void bind_policy(py::module_& m) {
  py::class_<PyPolicy>(m, "Policy", "a runtime blob (f32 or fixed point), one runtime context per drone")
      .def(py::init<const std::string&, int>(), py::arg("blob_path"), py::arg("drones") = 1)
      .def("step", &PyPolicy::step, py::arg("features"))
      .def("step_drone", &PyPolicy::step_drone, py::arg("drone"), py::arg("features"))
      .def("reset", &PyPolicy::reset, py::arg("drones") = py::none())
      .def_property_readonly("drones", &PyPolicy::drones)
      .def_property_readonly("obs_dim", &PyPolicy::obs_dim)
      .def_property_readonly("feature_dim", &PyPolicy::feature_dim)
      .def_property_readonly("fixed", &PyPolicy::fixed)
      .def_property_readonly("decision_hz", &PyPolicy::decision_hz)
      .def_property_readonly("speed_limit", &PyPolicy::speed_limit)
      .def_property_readonly("action_mapping", &PyPolicy::action_mapping)
      .def_property_readonly("arena_bytes", &PyPolicy::arena_bytes);
}

}  // namespace dtppo::python
