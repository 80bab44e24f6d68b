#include "sim/collision_world.h"

#include <box2d/b2_dynamic_tree.h>
#include <ccd/ccd.h>

#include <algorithm>
#include <cmath>

namespace dtppo::sim {
namespace {

struct Sphere {
  Eigen::Vector3d c;
  double r;
};

void support_obstacle(const void* obj, const ccd_vec3_t* dir, ccd_vec3_t* out) {
  const Obstacle& o = *static_cast<const Obstacle*>(obj);
  const double dx = ccdVec3X(dir), dy = ccdVec3Y(dir), dz = ccdVec3Z(dir);
  double x = 0, y = 0, z = 0;
  switch (o.kind) {
    case ShapeKind::Box:
      x = dx >= 0 ? o.half[0] : -o.half[0];
      y = dy >= 0 ? o.half[1] : -o.half[1];
      z = dz >= 0 ? o.half[2] : -o.half[2];
      break;
    case ShapeKind::Cylinder: {
      const double n = std::sqrt(dx * dx + dy * dy);
      if (n > 0) x = o.half[0] * dx / n, y = o.half[0] * dy / n;
      z = dz >= 0 ? o.half[2] : -o.half[2];
      break;
    }
    case ShapeKind::Sphere: {
      const double n = std::sqrt(dx * dx + dy * dy + dz * dz);
      if (n > 0) x = o.half[0] * dx / n, y = o.half[0] * dy / n, z = o.half[0] * dz / n;
      break;
    }
  }
  ccdVec3Set(out, o.center[0] + x, o.center[1] + y, o.center[2] + z);
}

void center_obstacle(const void* obj, ccd_vec3_t* out) {
  const Obstacle& o = *static_cast<const Obstacle*>(obj);
  ccdVec3Set(out, o.center[0], o.center[1], o.center[2]);
}

void support_sphere(const void* obj, const ccd_vec3_t* dir, ccd_vec3_t* out) {
  const Sphere& s = *static_cast<const Sphere*>(obj);
  const double dx = ccdVec3X(dir), dy = ccdVec3Y(dir), dz = ccdVec3Z(dir);
  const double n = std::sqrt(dx * dx + dy * dy + dz * dz);
  const double k = n > 0 ? s.r / n : 0;
  ccdVec3Set(out, s.c[0] + k * dx, s.c[1] + k * dy, s.c[2] + k * dz);
}

void center_sphere(const void* obj, ccd_vec3_t* out) {
  const Sphere& s = *static_cast<const Sphere*>(obj);
  ccdVec3Set(out, s.c[0], s.c[1], s.c[2]);
}

ccd_t make_ccd() {
  ccd_t ccd;
  CCD_INIT(&ccd);
  ccd.support1 = support_obstacle;
  ccd.center1 = center_obstacle;
  ccd.support2 = support_sphere;
  ccd.center2 = center_sphere;
  ccd.max_iterations = 100;
  ccd.mpr_tolerance = 1e-9;
  return ccd;
}

b2AABB footprint(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  // Box2D stores float: round outwards so the broad phase stays conservative.
  b2AABB a;
  a.lowerBound.Set(std::nextafter(static_cast<float>(lo[0]), -1e30f),
                   std::nextafter(static_cast<float>(lo[1]), -1e30f));
  a.upperBound.Set(std::nextafter(static_cast<float>(hi[0]), 1e30f),
                   std::nextafter(static_cast<float>(hi[1]), 1e30f));
  return a;
}

}  // namespace

CollisionWorld::CollisionWorld(const Map& map)
    : obstacles_(map.obstacles), arena_(map.def.arena), tree_(std::make_unique<b2DynamicTree>()) {
  for (auto& o : obstacles_) tree_->CreateProxy(footprint(o.center - o.half, o.center + o.half), &o);
  if (!obstacles_.empty()) tree_->RebuildBottomUp();
}

CollisionWorld::~CollisionWorld() = default;

int CollisionWorld::obstacle_contacts(const Eigen::Vector3d& c, double r, Contact* out, int max) const {
  struct Query {
    const b2DynamicTree* tree;
    Sphere s;
    ccd_t ccd;
    Contact* out;
    int max, n;
    bool QueryCallback(int32 id) {
      const Obstacle& o = *static_cast<const Obstacle*>(tree->GetUserData(id));
      // Exact (double) AABB overlap first: the tree's boxes are float and fattened.
      for (int i = 0; i < 3; ++i)
        if (std::fabs(s.c[i] - o.center[i]) > o.half[i] + s.r) return true;
      // libccd MPR decides whether they touch; the depth and normal come from
      // the exact closest point (MPR's depth is along the centre line, cm off here).
      if (n < max && ccdMPRIntersect(&o, &s, &ccd)) {
        const double depth = s.r - signed_distance(o, s.c);
        if (depth > 0) {
          out[n].depth = depth;
          out[n].normal = surface_normal(o, s.c);
          ++n;
        }
      }
      return true;
    }
  } q{tree_.get(), {c, r}, make_ccd(), out, max, 0};
  tree_->Query(&q, footprint(c - Eigen::Vector3d::Constant(r), c + Eigen::Vector3d::Constant(r)));
  return q.n;
}

int CollisionWorld::arena_contacts(const Eigen::Vector3d& c, double r, Contact* out, int max) const {
  const double size[3] = {arena_.size_x, arena_.size_y, arena_.size_z};
  int n = 0;
  for (int i = 0; i < 3 && n < max; ++i) {
    if (c[i] - r < 0) {
      out[n].depth = r - c[i];
      out[n].normal = Eigen::Vector3d::Unit(i);
      ++n;
    }
    if (n < max && c[i] + r > size[i]) {
      out[n].depth = c[i] + r - size[i];
      out[n].normal = -Eigen::Vector3d::Unit(i);
      ++n;
    }
  }
  return n;
}

double CollisionWorld::clearance(const Eigen::Vector3d& c, double cap) const {
  double best =
      std::min({cap, c[0], arena_.size_x - c[0], c[1], arena_.size_y - c[1], c[2], arena_.size_z - c[2]});
  struct Query {
    const b2DynamicTree* tree;
    Eigen::Vector3d c;
    double best;
    bool QueryCallback(int32 id) {
      const Obstacle& o = *static_cast<const Obstacle*>(tree->GetUserData(id));
      best = std::min(best, signed_distance(o, c));
      return true;
    }
  } q{tree_.get(), c, best};
  tree_->Query(&q, footprint(c - Eigen::Vector3d::Constant(cap), c + Eigen::Vector3d::Constant(cap)));
  return q.best;
}

double CollisionWorld::ray(const Eigen::Vector3d& p, const Eigen::Vector3d& d, double range) const {
  // Arena faces first: they cap the range for the tree query.
  const double size[3] = {arena_.size_x, arena_.size_y, arena_.size_z};
  double best = range;
  for (int i = 0; i < 3; ++i) {
    if (d[i] > 0) best = std::min(best, std::max(0.0, (size[i] - p[i]) / d[i]));
    if (d[i] < 0) best = std::min(best, std::max(0.0, -p[i] / d[i]));
  }
  const double dxy = std::sqrt(d[0] * d[0] + d[1] * d[1]);
  if (dxy > 1e-9 * best) {
    // A ray with a horizontal part: Box2D ray cast over the footprints.
    struct Cast {
      const b2DynamicTree* tree;
      Eigen::Vector3d p, d;
      double best, t_scale;
      float RayCastCallback(const b2RayCastInput& in, int32 id) {
        const Obstacle& o = *static_cast<const Obstacle*>(tree->GetUserData(id));
        const double t = ray_hit(o, p, d, best);
        if (t < best) {
          best = t;
          return std::max(1e-6f, static_cast<float>(t / t_scale * 1.0000001) + 1e-6f);
        }
        return in.maxFraction;
      }
    } cast{tree_.get(), p, d, best, best};
    b2RayCastInput in;
    in.p1.Set(static_cast<float>(p[0]), static_cast<float>(p[1]));
    in.p2.Set(static_cast<float>(p[0] + d[0] * best), static_cast<float>(p[1] + d[1] * best));
    in.maxFraction = 1.0f;
    if (best > 0 && (in.p2 - in.p1).LengthSquared() > 0) tree_->RayCast(&cast, in);
    return cast.best;
  }
  // Straight up or down: the obstacles whose footprint holds p.
  struct Query {
    const b2DynamicTree* tree;
    Eigen::Vector3d p, d;
    double best;
    bool QueryCallback(int32 id) {
      const Obstacle& o = *static_cast<const Obstacle*>(tree->GetUserData(id));
      best = std::min(best, ray_hit(o, p, d, best));
      return true;
    }
  } q{tree_.get(), p, d, best};
  tree_->Query(&q, footprint(p, p));
  return q.best;
}

}  // namespace dtppo::sim
