// System identification of the drone model from a flight log (`dtppo tune sysid`):
// Ceres nonlinear least squares on one-control-step-ahead predictions. From
// logged state k and the RPMs held during step k, the DYN model with candidate
// parameters predicts state k+1; the residual is its difference from the log.
//
// What a log of states and RPMs can tell: the dynamics depend only on kf/m,
// kf/J and km/J (scale every mass-like parameter by c and the flight is the
// same), so one absolute quantity must be pinned. Mass is pinned by default
// (weigh the drone: --mass); freeing it together with kf is reported as not
// identifiable rather than returning an arbitrary split.
#pragma once

#include <string>
#include <vector>

#include "sim/flight_trace.h"

namespace dtppo::tune {

// The drone parameters the fit may free, by name: mass kf km ixx iyy izz.
const std::vector<std::string>& sysid_parameter_names();

struct SysidDef {
  sim::DroneParams initial = sim::DefaultCf2x();  // starting point; pinned parameters keep these values
  sim::RatesDef rates = sim::DefaultRates();      // ctrl_hz of the log, physics_hz of the model
  std::vector<std::string> free = {"kf", "km", "ixx", "iyy", "izz"};
  double max_factor = 2.0;   // bounds: initial / max_factor <= p <= initial * max_factor
  double huber_scale = 3.0;  // robust loss on whitened residuals (outlier rows count less)
  int max_iterations = 100;
};

inline SysidDef DefaultSysidDef() {
  return SysidDef{};
}

struct SysidParameter {
  std::string name;
  double initial = 0;
  double value = 0;
  double stddev = 0;  // 1-sigma from the Ceres covariance, scaled by the residual variance
};

struct SysidResult {
  sim::DroneParams fitted;
  std::vector<SysidParameter> parameters;  // the free ones, in SysidDef::free order
  // RMS of the one-step residuals per group, before and after the fit.
  double rms_vel_before = 0, rms_vel_after = 0;    // m/s
  double rms_rate_before = 0, rms_rate_after = 0;  // rad/s
  int rows_used = 0;
  int iterations = 0;
  bool converged = false;
  std::string summary;  // Ceres' brief report
};

// Throws std::invalid_argument for a bad definition or log (too few rows,
// non-finite values, unknown parameter names) and std::runtime_error when the
// free parameters are not identifiable from the log.
SysidResult fit_drone_model(const SysidDef& def, const std::vector<sim::TraceRow>& log);

// Reads a `dtppo sim trace` CSV (the columns of the gym-pybullet-drones golden
// files). Throws std::invalid_argument naming a missing column or a bad row.
std::vector<sim::TraceRow> read_flight_log(std::istream& in, const std::string& source);

// The fitted model as a YAML config fragment (sim.drone.* keys).
std::string drone_model_yaml(const SysidResult& r);

}  // namespace dtppo::tune
