#include "sim/obstacle.h"

#include <algorithm>
#include <cmath>

namespace dtppo::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Ray against the slab [lo, hi] on one axis: narrows [t0, t1]; false when empty.
bool slab(double p, double d, double lo, double hi, double& t0, double& t1) {
  if (d == 0) return p >= lo && p <= hi;
  double a = (lo - p) / d, b = (hi - p) / d;
  if (a > b) std::swap(a, b);
  t0 = std::max(t0, a);
  t1 = std::min(t1, b);
  return t0 <= t1;
}

}  // namespace

double volume(const Obstacle& o) {
  switch (o.kind) {
    case ShapeKind::Box: return 8 * o.half[0] * o.half[1] * o.half[2];
    case ShapeKind::Cylinder: return kPi * o.half[0] * o.half[0] * 2 * o.half[2];
    case ShapeKind::Sphere: return 4.0 / 3.0 * kPi * o.half[0] * o.half[0] * o.half[0];
  }
  return 0;
}

double signed_distance(const Obstacle& o, const Eigen::Vector3d& p) {
  const Eigen::Vector3d q = p - o.center;
  switch (o.kind) {
    case ShapeKind::Box: {
      const Eigen::Vector3d e = q.cwiseAbs() - o.half;
      const double outside = e.cwiseMax(0.0).norm();
      return outside + std::min(e.maxCoeff(), 0.0);
    }
    case ShapeKind::Cylinder: {
      const double er = std::sqrt(q[0] * q[0] + q[1] * q[1]) - o.half[0];
      const double ez = std::fabs(q[2]) - o.half[2];
      const double outside =
          std::sqrt(std::max(er, 0.0) * std::max(er, 0.0) + std::max(ez, 0.0) * std::max(ez, 0.0));
      return outside + std::min(std::max(er, ez), 0.0);
    }
    case ShapeKind::Sphere: return q.norm() - o.half[0];
  }
  return 0;
}

Eigen::Vector3d surface_normal(const Obstacle& o, const Eigen::Vector3d& p) {
  const Eigen::Vector3d q = p - o.center;
  switch (o.kind) {
    case ShapeKind::Box: {
      const Eigen::Vector3d e = q.cwiseAbs() - o.half;
      if (e.maxCoeff() > 0) {  // outside: from the closest point
        const Eigen::Vector3d c = q.cwiseMax(-o.half).cwiseMin(o.half);
        return (q - c).normalized();
      }
      int axis = 0;  // inside: the nearest face
      e.maxCoeff(&axis);
      return Eigen::Vector3d::Unit(axis) * (q[axis] >= 0 ? 1.0 : -1.0);
    }
    case ShapeKind::Cylinder: {
      const double rho = std::sqrt(q[0] * q[0] + q[1] * q[1]);
      const Eigen::Vector3d radial =
          rho > 0 ? Eigen::Vector3d(q[0] / rho, q[1] / rho, 0) : Eigen::Vector3d::UnitX();
      const double er = rho - o.half[0], ez = std::fabs(q[2]) - o.half[2];
      const Eigen::Vector3d up(0, 0, q[2] >= 0 ? 1.0 : -1.0);
      if (er > 0 && ez > 0) return (er * radial + ez * up).normalized();
      if (er > 0) return radial;
      if (ez > 0) return up;
      return er > ez ? radial : up;
    }
    case ShapeKind::Sphere: {
      const double n = q.norm();
      return n > 0 ? Eigen::Vector3d(q / n) : Eigen::Vector3d::UnitZ();
    }
  }
  return Eigen::Vector3d::UnitZ();
}

double ray_hit(const Obstacle& o, const Eigen::Vector3d& p, const Eigen::Vector3d& d, double t_max) {
  const Eigen::Vector3d q = p - o.center;
  double t0 = 0, t1 = t_max;
  switch (o.kind) {
    case ShapeKind::Box:
      for (int i = 0; i < 3; ++i)
        if (!slab(q[i], d[i], -o.half[i], o.half[i], t0, t1)) return t_max;
      return t0;
    case ShapeKind::Cylinder: {
      if (!slab(q[2], d[2], -o.half[2], o.half[2], t0, t1)) return t_max;
      const double a = d[0] * d[0] + d[1] * d[1];
      const double c = q[0] * q[0] + q[1] * q[1] - o.half[0] * o.half[0];
      if (a == 0) return c <= 0 ? t0 : t_max;
      const double b = q[0] * d[0] + q[1] * d[1];
      const double disc = b * b - a * c;
      if (disc < 0) return t_max;
      const double s = std::sqrt(disc);
      t0 = std::max(t0, (-b - s) / a);
      t1 = std::min(t1, (-b + s) / a);
      return t0 <= t1 ? t0 : t_max;
    }
    case ShapeKind::Sphere: {
      const double b = q.dot(d);
      const double c = q.squaredNorm() - o.half[0] * o.half[0];
      if (c <= 0) return 0;
      const double disc = b * b - c;
      if (disc < 0) return t_max;
      const double t = -b - std::sqrt(disc);
      return (t >= 0 && t <= t_max) ? t : t_max;
    }
  }
  return t_max;
}

}  // namespace dtppo::sim
