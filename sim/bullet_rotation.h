// Bullet's quaternion conventions, ported operation by operation so that the
// sim rounds the way pybullet does. Quaternions are [x, y, z, w].
#pragma once

#include <Eigen/Core>

namespace dtppo::sim {

using Quat = Eigen::Vector4d;  // x, y, z, w (Bullet order)

// btMatrix3x3::setRotation: the rotation of q/|q| (body -> world), row-major semantics.
Eigen::Matrix3d matrix_from_quaternion(const Quat& q);
// btMatrix3x3::getRotation: back to a quaternion (Bullet's branch order).
Quat quaternion_from_matrix(const Eigen::Matrix3d& m);
// pybullet getEulerFromQuaternion: roll, pitch, yaw with R = Rz(yaw) Ry(pitch) Rx(roll).
Eigen::Vector3d euler_from_quaternion(const Quat& q);

}  // namespace dtppo::sim
