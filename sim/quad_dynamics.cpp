#include "sim/quad_dynamics.h"

#include <cmath>

namespace dtppo::sim {

Quat integrate_quaternion(const Quat& q, const Eigen::Vector3d& w, double dt) {
  const double norm = std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
  if (norm <= 1e-8) return q;  // np.isclose(|w|, 0)
  const double p = w[0], qq = w[1], r = w[2];
  const double lam[4][4] = {{0, r * .5, -qq * .5, p * .5},
                            {-r * .5, 0, p * .5, qq * .5},
                            {qq * .5, -p * .5, 0, r * .5},
                            {-p * .5, -qq * .5, -r * .5, 0}};
  const double theta = norm * dt / 2;
  const double c = std::cos(theta), sn = std::sin(theta), k = 2 / norm;
  Quat out;
  for (int i = 0; i < 4; ++i) {
    double acc = 0.0;
    for (int j = 0; j < 4; ++j) {
      const double m = (i == j ? c : 0.0) + k * lam[i][j] * sn;
      acc += m * q[j];
    }
    out[i] = acc;
  }
  return out;
}

void dyn_substep(const DroneParams& p, const double rpm[4], double dt, QuadState& s) {
  const Eigen::Matrix3d rot = matrix_from_quaternion(s.quat);
  double f[4], zt[4];
  for (int i = 0; i < 4; ++i) {
    const double r2 = rpm[i] * rpm[i];
    f[i] = r2 * p.kf;
    zt[i] = r2 * p.km;
  }
  const double thrust = ((f[0] + f[1]) + f[2]) + f[3];
  const double fw[3] = {rot(0, 2) * thrust, rot(1, 2) * thrust, rot(2, 2) * thrust - p.weight()};
  const double arm = p.arm / std::sqrt(2.0);
  double tau[3] = {-(f[0] + f[1] - f[2] - f[3]) * arm, (-f[0] + f[1] + f[2] - f[3]) * arm,
                   -zt[0] + zt[1] - zt[2] + zt[3]};
  const Eigen::Vector3d& w = s.body_rates;
  const double jw[3] = {p.ixx * w[0], p.iyy * w[1], p.izz * w[2]};
  tau[0] -= w[1] * jw[2] - w[2] * jw[1];
  tau[1] -= w[2] * jw[0] - w[0] * jw[2];
  tau[2] -= w[0] * jw[1] - w[1] * jw[0];
  // J_INV @ tau with J diagonal: multiply by the reciprocal, as numpy's inverse does.
  const double wdot[3] = {(1.0 / p.ixx) * tau[0], (1.0 / p.iyy) * tau[1], (1.0 / p.izz) * tau[2]};
  for (int i = 0; i < 3; ++i) {
    s.vel[i] = s.vel[i] + dt * (fw[i] / p.mass);
    s.body_rates[i] = s.body_rates[i] + dt * wdot[i];
    s.pos[i] = s.pos[i] + dt * s.vel[i];
  }
  const Quat q_new = integrate_quaternion(s.quat, s.body_rates, dt);
  // resetBaseVelocity(v, R(q_k) w_{k+1}): upstream observes this world rate.
  for (int i = 0; i < 3; ++i)
    s.ang_vel[i] = rot(i, 0) * s.body_rates[0] + rot(i, 1) * s.body_rates[1] + rot(i, 2) * s.body_rates[2];
  // Bullet keeps the pose as a transform: quaternion -> matrix -> quaternion.
  s.quat = quaternion_from_matrix(matrix_from_quaternion(q_new));
  s.rpy = euler_from_quaternion(s.quat);
}

}  // namespace dtppo::sim
