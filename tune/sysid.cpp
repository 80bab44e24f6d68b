#include "sysid.h"

#include <ceres/ceres.h>

#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include "sim/quad_dynamics.h"

namespace dtppo::tune {
namespace {

// Residual scales: whitening so velocity and rate errors weigh alike and the
// robust loss has a meaningful knee (typical one-step errors of a real log).
constexpr double kVelScale = 1e-3;   // m/s
constexpr double kRateScale = 1e-2;  // rad/s

double& param_ref(sim::DroneParams& p, const std::string& name) {
  if (name == "mass") return p.mass;
  if (name == "kf") return p.kf;
  if (name == "km") return p.km;
  if (name == "ixx") return p.ixx;
  if (name == "iyy") return p.iyy;
  if (name == "izz") return p.izz;
  throw std::invalid_argument("sysid: unknown parameter '" + name + "' (known: mass kf km ixx iyy izz)");
}

// Parameters are fitted as log-factors of the initial values: positive by
// construction and all of order one, whatever their units.
sim::DroneParams apply(const SysidDef& def, const double* log_factor) {
  sim::DroneParams p = def.initial;
  for (std::size_t i = 0; i < def.free.size(); ++i) param_ref(p, def.free[i]) *= std::exp(log_factor[i]);
  return p;
}

// Predicted state of row k+1 from row k, minus the logged one, whitened.
void one_step_residual(const SysidDef& def, const sim::DroneParams& p, const sim::TraceRow& from,
                       const sim::TraceRow& to, double* r) {
  sim::QuadState s = from.state;
  const double dt = def.rates.physics_dt();
  for (int k = 0; k < def.rates.substeps_per_ctrl(); ++k) sim::dyn_substep(p, from.rpm.data(), dt, s);
  for (int i = 0; i < 3; ++i) {
    r[i] = (s.vel[i] - to.state.vel[i]) / kVelScale;
    r[3 + i] = (s.body_rates[i] - to.state.body_rates[i]) / kRateScale;
  }
}

struct StepCost {
  const SysidDef* def;
  const sim::TraceRow* from;
  const sim::TraceRow* to;
  bool operator()(double const* const* params, double* residuals) const {
    one_step_residual(*def, apply(*def, params[0]), *from, *to, residuals);
    return true;
  }
};

void rms(const SysidDef& def, const sim::DroneParams& p, const std::vector<std::size_t>& rows,
         const std::vector<sim::TraceRow>& log, double& vel, double& rate) {
  double sv = 0, sr = 0;
  for (std::size_t k : rows) {
    double r[6];
    one_step_residual(def, p, log[k], log[k + 1], r);
    for (int i = 0; i < 3; ++i) {
      sv += r[i] * r[i] * kVelScale * kVelScale;
      sr += r[3 + i] * r[3 + i] * kRateScale * kRateScale;
    }
  }
  const double n = 3.0 * static_cast<double>(rows.size());
  vel = std::sqrt(sv / n);
  rate = std::sqrt(sr / n);
}

bool finite_row(const sim::TraceRow& r) {
  const auto& s = r.state;
  return s.vel.allFinite() && s.body_rates.allFinite() && s.pos.allFinite() && std::isfinite(r.rpm[0]) &&
         std::isfinite(r.rpm[1]) && std::isfinite(r.rpm[2]) && std::isfinite(r.rpm[3]) &&
         std::isfinite(s.quat[0]) && std::isfinite(s.quat[1]) && std::isfinite(s.quat[2]) &&
         std::isfinite(s.quat[3]) && std::isfinite(r.t);
}

}  // namespace

const std::vector<std::string>& sysid_parameter_names() {
  static const std::vector<std::string> kNames = {"mass", "kf", "km", "ixx", "iyy", "izz"};
  return kNames;
}

SysidResult fit_drone_model(const SysidDef& def, const std::vector<sim::TraceRow>& log) {
  sim::validate(def.rates);
  sim::validate(def.initial);
  if (def.free.empty()) throw std::invalid_argument("sysid: no parameter to fit");
  if (!(def.max_factor > 1.0)) throw std::invalid_argument("sysid: max_factor must be > 1");
  if (def.max_iterations <= 0) throw std::invalid_argument("sysid: the iteration budget must be positive");
  bool has_mass = false, has_kf = false;
  for (std::size_t i = 0; i < def.free.size(); ++i) {
    sim::DroneParams probe;
    param_ref(probe, def.free[i]);  // throws on an unknown name
    for (std::size_t j = 0; j < i; ++j)
      if (def.free[j] == def.free[i])
        throw std::invalid_argument("sysid: parameter '" + def.free[i] + "' twice");
    has_mass |= def.free[i] == "mass";
    has_kf |= def.free[i] == "kf";
  }
  if (has_mass && has_kf)
    throw std::runtime_error(
        "sysid: mass and kf are not separately identifiable from states and RPMs (only kf/mass is); pin "
        "the measured mass (--mass) and fit kf");

  // Consecutive control steps only: a gap in t (a cut log) breaks the one-step model.
  const double dt = def.rates.ctrl_dt();
  std::vector<std::size_t> rows;
  for (std::size_t k = 0; k + 1 < log.size(); ++k) {
    if (!finite_row(log[k]) || !finite_row(log[k + 1]))
      throw std::invalid_argument("sysid: log row " + std::to_string(k + 1) + " holds a NaN or Inf");
    if (std::abs(log[k + 1].t - log[k].t - dt) < 1e-6 * dt + 1e-9) rows.push_back(k);
  }
  if (rows.size() < 2 * def.free.size() + 10)
    throw std::invalid_argument("sysid: only " + std::to_string(rows.size()) +
                                " consecutive control steps at the log's rate (" +
                                std::to_string(def.rates.ctrl_hz) + " Hz); check --ctrl-hz or log longer");

  const int n = static_cast<int>(def.free.size());
  std::vector<double> theta(def.free.size(), 0.0);
  ceres::Problem problem;
  for (std::size_t k : rows) {
    auto* cost = new ceres::DynamicNumericDiffCostFunction<StepCost, ceres::CENTRAL>(
        new StepCost{&def, &log[k], &log[k + 1]});
    cost->AddParameterBlock(n);
    cost->SetNumResiduals(6);
    problem.AddResidualBlock(cost, new ceres::HuberLoss(def.huber_scale), theta.data());
  }
  const double bound = std::log(def.max_factor);
  for (int i = 0; i < n; ++i) {
    problem.SetParameterLowerBound(theta.data(), i, -bound);
    problem.SetParameterUpperBound(theta.data(), i, bound);
  }

  SysidResult out;
  out.rows_used = static_cast<int>(rows.size());
  rms(def, def.initial, rows, log, out.rms_vel_before, out.rms_rate_before);

  ceres::Solver::Options opts;
  opts.linear_solver_type = ceres::DENSE_QR;
  opts.max_num_iterations = def.max_iterations;
  opts.function_tolerance = 1e-12;
  opts.parameter_tolerance = 1e-12;
  opts.gradient_tolerance = 1e-14;
  opts.num_threads = 1;
  opts.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(opts, &problem, &summary);
  out.iterations = static_cast<int>(summary.iterations.size());
  out.converged = summary.termination_type == ceres::CONVERGENCE;
  out.summary = summary.BriefReport();
  out.fitted = apply(def, theta.data());
  rms(def, out.fitted, rows, log, out.rms_vel_after, out.rms_rate_after);

  // A parameter the log says nothing about (its Jacobian column vanishes, e.g.
  // an inertia in a flight that never rotates) is reported, not returned.
  ceres::CRSMatrix jac;
  problem.Evaluate(ceres::Problem::EvaluateOptions(), nullptr, nullptr, nullptr, &jac);
  std::vector<double> col_norm(def.free.size(), 0.0);
  for (std::size_t k = 0; k < jac.values.size(); ++k)
    col_norm[static_cast<std::size_t>(jac.cols[k])] += jac.values[k] * jac.values[k];
  for (std::size_t i = 0; i < col_norm.size(); ++i)
    if (!(std::sqrt(col_norm[i]) > 1e-6))
      throw std::runtime_error("sysid: this log holds no information about '" + def.free[i] +
                               "' (too little excitation: fly manoeuvres that roll, pitch and yaw)");

  // Covariance of the log-factors, scaled by the residual variance (the scales
  // above are guesses; the fit's own residuals say how noisy the log is).
  ceres::Covariance::Options copts;
  copts.algorithm_type = ceres::DENSE_SVD;
  copts.min_reciprocal_condition_number = 1e-12;
  copts.null_space_rank = 0;
  ceres::Covariance covariance(copts);
  std::vector<std::pair<const double*, const double*>> blocks = {{theta.data(), theta.data()}};
  if (!covariance.Compute(blocks, &problem))
    throw std::runtime_error(
        "sysid: the free parameters are not identifiable from this log (too little excitation: fly "
        "manoeuvres that roll, pitch and yaw)");
  std::vector<double> cov(static_cast<std::size_t>(n * n));
  covariance.GetCovarianceBlock(theta.data(), theta.data(), cov.data());
  const double dof = std::max(1.0, 6.0 * static_cast<double>(rows.size()) - n);
  const double sigma2 = 2.0 * summary.final_cost / dof;

  for (int i = 0; i < n; ++i) {
    SysidParameter p;
    p.name = def.free[static_cast<std::size_t>(i)];
    sim::DroneParams init = def.initial;
    p.initial = param_ref(init, p.name);
    p.value = param_ref(out.fitted, p.name);
    // d(value)/d(log factor) = value.
    p.stddev = p.value * std::sqrt(std::max(0.0, cov[static_cast<std::size_t>(i * n + i)] * sigma2));
    out.parameters.push_back(p);
  }
  return out;
}

std::vector<sim::TraceRow> read_flight_log(std::istream& in, const std::string& source) {
  const std::vector<std::string> cols = {"t",  "x",    "y",    "z",      "vx",     "vy",
                                         "vz", "rpm0", "rpm1", "rpm2",   "rpm3",   "qx",
                                         "qy", "qz",   "qw",   "p_body", "q_body", "r_body"};
  const auto table = sim::read_csv_columns(in, cols, source);
  std::vector<sim::TraceRow> rows(table.size());
  for (std::size_t k = 0; k < table.size(); ++k) {
    const auto& v = table[k];
    auto& r = rows[k];
    r.t = v[0];
    r.state.pos = {v[1], v[2], v[3]};
    r.state.vel = {v[4], v[5], v[6]};
    r.rpm = {v[7], v[8], v[9], v[10]};
    r.state.quat = sim::Quat(v[11], v[12], v[13], v[14]);
    r.state.body_rates = {v[15], v[16], v[17]};
    if (!finite_row(r))
      throw std::invalid_argument(source + ": row " + std::to_string(k + 1) + " holds a NaN or Inf");
  }
  return rows;
}

std::string drone_model_yaml(const SysidResult& r) {
  std::ostringstream o;
  o << std::setprecision(10);
  o << "# Drone model fitted by `dtppo tune sysid` (" << r.rows_used << " control steps).\n";
  for (const auto& p : r.parameters)
    o << "#   " << p.name << " = " << p.value << " +- " << p.stddev << " (initial " << p.initial << ")\n";
  o << "sim:\n  drone:\n";
  o << "    mass: " << r.fitted.mass << "\n    kf: " << r.fitted.kf << "\n    km: " << r.fitted.km << "\n";
  o << "    ixx: " << r.fitted.ixx << "\n    iyy: " << r.fitted.iyy << "\n    izz: " << r.fitted.izz << "\n";
  return o.str();
}

}  // namespace dtppo::tune
