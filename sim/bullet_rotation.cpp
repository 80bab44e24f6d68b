#include "sim/bullet_rotation.h"

#include <cmath>

namespace dtppo::sim {

Eigen::Matrix3d matrix_from_quaternion(const Quat& q) {
  const double x = q[0], y = q[1], z = q[2], w = q[3];
  const double d = x * x + y * y + z * z + w * w;
  const double s = 2.0 / d;
  const double xs = x * s, ys = y * s, zs = z * s;
  const double wx = w * xs, wy = w * ys, wz = w * zs;
  const double xx = x * xs, xy = x * ys, xz = x * zs;
  const double yy = y * ys, yz = y * zs, zz = z * zs;
  Eigen::Matrix3d m;
  m << 1.0 - (yy + zz), xy - wz, xz + wy,  //
      xy + wz, 1.0 - (xx + zz), yz - wx,   //
      xz - wy, yz + wx, 1.0 - (xx + yy);
  return m;
}

Quat quaternion_from_matrix(const Eigen::Matrix3d& m) {
  const double trace = m(0, 0) + m(1, 1) + m(2, 2);
  double t[4];
  if (trace > 0.0) {
    double s = std::sqrt(trace + 1.0);
    t[3] = s * 0.5;
    s = 0.5 / s;
    t[0] = (m(2, 1) - m(1, 2)) * s;
    t[1] = (m(0, 2) - m(2, 0)) * s;
    t[2] = (m(1, 0) - m(0, 1)) * s;
  } else {
    const int i = m(0, 0) < m(1, 1) ? (m(1, 1) < m(2, 2) ? 2 : 1) : (m(0, 0) < m(2, 2) ? 2 : 0);
    const int j = (i + 1) % 3;
    const int k = (i + 2) % 3;
    double s = std::sqrt(m(i, i) - m(j, j) - m(k, k) + 1.0);
    t[i] = s * 0.5;
    s = 0.5 / s;
    t[3] = (m(k, j) - m(j, k)) * s;
    t[j] = (m(j, i) + m(i, j)) * s;
    t[k] = (m(k, i) + m(i, k)) * s;
  }
  return Quat(t[0], t[1], t[2], t[3]);
}

Eigen::Vector3d euler_from_quaternion(const Quat& q) {
  const double x = q[0], y = q[1], z = q[2], w = q[3];
  const double squ = w * w, sqx = x * x, sqy = y * y, sqz = z * z;
  const double sarg = -2.0 * (x * z - w * y);
  constexpr double kHalfPi = 1.5707963267948966;
  if (sarg <= -0.99999) return {0.0, -kHalfPi, 2.0 * std::atan2(x, -y)};
  if (sarg >= 0.99999) return {0.0, kHalfPi, 2.0 * std::atan2(-x, y)};
  return {std::atan2(2.0 * (y * z + w * x), squ - sqx - sqy + sqz), std::asin(sarg),
          std::atan2(2.0 * (x * y + w * z), squ + sqx - sqy - sqz)};
}

}  // namespace dtppo::sim
