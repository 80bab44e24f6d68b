#include "sim/dsl_pid_control.h"

#include <algorithm>
#include <cmath>

namespace dtppo::sim {
namespace {

double clip(double v, double lo, double hi) {
  return std::min(std::max(v, lo), hi);
}

Eigen::Vector3d cross(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

double norm(const Eigen::Vector3d& a) {
  return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
}

// scipy Rotation.from_matrix(m).as_euler('XYZ'): intrinsic X, Y, Z; m = Rx(a) Ry(b) Rz(c).
Eigen::Vector3d euler_xyz_from_matrix(const Eigen::Matrix3d& m) {
  return {std::atan2(-m(1, 2), m(2, 2)), std::asin(clip(m(0, 2), -1.0, 1.0)), std::atan2(-m(0, 1), m(0, 0))};
}

// scipy Rotation.from_euler('XYZ', e).as_matrix() = Rx(a) Ry(b) Rz(c).
Eigen::Matrix3d matrix_from_euler_xyz(const Eigen::Vector3d& e) {
  const double ca = std::cos(e[0]), sa = std::sin(e[0]);
  const double cb = std::cos(e[1]), sb = std::sin(e[1]);
  const double cc = std::cos(e[2]), sc = std::sin(e[2]);
  Eigen::Matrix3d m;
  m << cb * cc, -cb * sc, sb,                                    //
      ca * sc + sa * sb * cc, ca * cc - sa * sb * sc, -sa * cb,  //
      sa * sc - ca * sb * cc, sa * cc + ca * sb * sc, ca * cb;
  return m;
}

}  // namespace

void dsl_pid_compute(const DroneParams& p, const DslPidGains& g, double dt, const QuadState& s,
                     const Eigen::Vector3d& target_pos, const Eigen::Vector3d& target_vel, double target_yaw,
                     DslPidState& c, double rpm_out[4]) {
  // Position stage (_dslPIDPositionControl).
  const Eigen::Matrix3d rot = matrix_from_quaternion(s.quat);
  Eigen::Vector3d pos_e, vel_e, thrust_v;
  for (int i = 0; i < 3; ++i) {
    pos_e[i] = target_pos[i] - s.pos[i];
    vel_e[i] = target_vel[i] - s.vel[i];
    c.integral_pos_e[i] = clip(c.integral_pos_e[i] + pos_e[i] * dt, -2., 2.);
  }
  c.integral_pos_e[2] = clip(c.integral_pos_e[2], -0.15, .15);
  const double gravity[3] = {0, 0, p.weight()};
  for (int i = 0; i < 3; ++i)
    thrust_v[i] =
        g.p_for[i] * pos_e[i] + g.i_for[i] * c.integral_pos_e[i] + g.d_for[i] * vel_e[i] + gravity[i];
  const double scalar =
      std::max(0., thrust_v[0] * rot(0, 2) + thrust_v[1] * rot(1, 2) + thrust_v[2] * rot(2, 2));
  const double thrust = (std::sqrt(scalar / (4 * p.kf)) - g.pwm2rpm_const) / g.pwm2rpm_scale;
  const double tn = norm(thrust_v);
  const Eigen::Vector3d z_ax(thrust_v[0] / tn, thrust_v[1] / tn, thrust_v[2] / tn);
  const Eigen::Vector3d x_c(std::cos(target_yaw), std::sin(target_yaw), 0);
  const Eigen::Vector3d zx = cross(z_ax, x_c);
  const double zxn = norm(zx);
  const Eigen::Vector3d y_ax(zx[0] / zxn, zx[1] / zxn, zx[2] / zxn);
  const Eigen::Vector3d x_ax = cross(y_ax, z_ax);
  Eigen::Matrix3d target_rot;
  target_rot.col(0) = x_ax;
  target_rot.col(1) = y_ax;
  target_rot.col(2) = z_ax;
  const Eigen::Vector3d target_euler = euler_xyz_from_matrix(target_rot);

  // Attitude stage (_dslPIDAttitudeControl).
  const Eigen::Matrix3d rt = matrix_from_euler_xyz(target_euler);
  Eigen::Matrix3d e;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      double a = 0, b = 0;
      for (int k = 0; k < 3; ++k) {
        a += rt(k, i) * rot(k, j);
        b += rot(k, i) * rt(k, j);
      }
      e(i, j) = a - b;
    }
  const double rot_e[3] = {e(2, 1), e(0, 2), e(1, 0)};
  double tau[3];
  for (int i = 0; i < 3; ++i) {
    const double rate_e = 0.0 - (s.rpy[i] - c.last_rpy[i]) / dt;
    c.last_rpy[i] = s.rpy[i];
    c.integral_rpy_e[i] = clip(c.integral_rpy_e[i] - rot_e[i] * dt, -1500., 1500.);
    if (i < 2) c.integral_rpy_e[i] = clip(c.integral_rpy_e[i], -1., 1.);
    tau[i] = clip(-g.p_tor[i] * rot_e[i] + g.d_tor[i] * rate_e + g.i_tor[i] * c.integral_rpy_e[i],
                  -g.torque_clip, g.torque_clip);
  }
  static constexpr double kMixer[4][3] = {{-.5, -.5, -1}, {-.5, .5, 1}, {.5, .5, -1}, {.5, -.5, 1}};
  for (int m = 0; m < 4; ++m) {
    const double mix = kMixer[m][0] * tau[0] + kMixer[m][1] * tau[1] + kMixer[m][2] * tau[2];
    const double pwm = clip(thrust + mix, g.min_pwm, g.max_pwm);
    rpm_out[m] = g.pwm2rpm_scale * pwm + g.pwm2rpm_const;
  }
}

}  // namespace dtppo::sim
