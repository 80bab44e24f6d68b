// The mutable rigid-body state of one drone, as gym-pybullet-drones keeps it.
#pragma once

#include <Eigen/Core>

#include "sim/bullet_rotation.h"

namespace dtppo::sim {

struct QuadState {
  Eigen::Vector3d pos = Eigen::Vector3d::Zero();         // world, m (ENU, z up)
  Quat quat = Quat(0, 0, 0, 1);                          // body -> world, as Bullet stores it
  Eigen::Vector3d rpy = Eigen::Vector3d::Zero();         // Bullet Euler angles of quat
  Eigen::Vector3d vel = Eigen::Vector3d::Zero();         // world, m/s
  Eigen::Vector3d body_rates = Eigen::Vector3d::Zero();  // body frame, rad/s (what DYN integrates)
  Eigen::Vector3d ang_vel = Eigen::Vector3d::Zero();     // world, rad/s, as upstream observes it
};

// A drone at rest at `pos`, level.
inline QuadState state_at_rest(const Eigen::Vector3d& pos) {
  QuadState s;
  s.pos = pos;
  return s;
}

}  // namespace dtppo::sim
