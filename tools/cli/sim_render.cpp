#include "sim_render.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "png_canvas.h"

namespace dtppo::cli {
namespace {

Rgb shade(double t, bool floating) {  // t: top height / arena height
  const auto v = static_cast<std::uint8_t>(210 - 130 * std::clamp(t, 0.0, 1.0));
  return floating ? Rgb{v, v, static_cast<std::uint8_t>(std::min(255, v + 40))} : Rgb{v, v, v};
}

}  // namespace

void render_map_png(const sim::Map& map, const std::vector<std::vector<Eigen::Vector3d>>& paths,
                    const std::string& png_path, int s) {
  const sim::ArenaDef& a = map.def.arena;
  const int m = 20, wx = static_cast<int>(a.size_x * s), wy = static_cast<int>(a.size_y * s),
            wz = static_cast<int>(a.size_z * s);
  Canvas c(2 * m + wx, 3 * m + wy + wz);
  // Top view: y up; side view (x-z) below it: z up.
  auto top = [&](const Eigen::Vector3d& p, double& px, double& py) {
    px = m + p[0] * s;
    py = m + (a.size_y - p[1]) * s;
  };
  auto side = [&](const Eigen::Vector3d& p, double& px, double& py) {
    px = m + p[0] * s;
    py = 2 * m + wy + (a.size_z - p[2]) * s;
  };
  std::vector<const sim::Obstacle*> order;
  for (const auto& o : map.obstacles) order.push_back(&o);
  std::sort(order.begin(), order.end(), [](auto* p, auto* q) {
    return p->center[2] + p->half[2] < q->center[2] + q->half[2];  // taller drawn last
  });
  for (const auto* o : order) {
    const bool floating = o->center[2] - o->half[2] > 1e-6;
    const Rgb col = shade((o->center[2] + o->half[2]) / a.size_z, floating);
    double x0, y0, x1, y1;
    if (o->kind == sim::ShapeKind::Box) {
      top(o->center - o->half, x0, y0);
      top(o->center + o->half, x1, y1);
      c.rect(static_cast<int>(x0), static_cast<int>(y0), static_cast<int>(x1), static_cast<int>(y1), col);
    } else {
      top(o->center, x0, y0);
      c.disc(x0, y0, o->half[0] * s, col);
    }
    if (o->kind == sim::ShapeKind::Sphere) {
      side(o->center, x0, y0);
      c.disc(x0, y0, o->half[0] * s, col);
    } else {
      side(o->center - o->half, x0, y0);
      side(o->center + o->half, x1, y1);
      c.rect(static_cast<int>(x0), static_cast<int>(y0), static_cast<int>(x1), static_cast<int>(y1), col);
    }
  }
  c.frame(m, m, m + wx, m + wy, {0, 0, 0});
  c.frame(m, 2 * m + wy, m + wx, 2 * m + wy + wz, {0, 0, 0});
  for (size_t i = 0; i < map.starts.size(); ++i) {
    double x0, y0, x1, y1;
    top(map.starts[i], x0, y0);
    top(map.goals[i], x1, y1);
    c.line(x0, y0, x1, y1, {170, 170, 170}, 4);
    side(map.starts[i], x0, y0);
    side(map.goals[i], x1, y1);
    c.line(x0, y0, x1, y1, {170, 170, 170}, 4);
  }
  for (size_t k = 0; k < paths.size(); ++k) {
    const Rgb col = palette(k);
    for (size_t i = 1; i < paths[k].size(); ++i) {
      double x0, y0, x1, y1;
      top(paths[k][i - 1], x0, y0);
      top(paths[k][i], x1, y1);
      c.line(x0, y0, x1, y1, col);
      side(paths[k][i - 1], x0, y0);
      side(paths[k][i], x1, y1);
      c.line(x0, y0, x1, y1, col);
    }
  }
  for (size_t i = 0; i < map.starts.size(); ++i) {
    double x, y;
    top(map.starts[i], x, y);
    c.disc(x, y, 4, {0, 160, 0});
    side(map.starts[i], x, y);
    c.disc(x, y, 4, {0, 160, 0});
    top(map.goals[i], x, y);
    c.disc(x, y, 4, {210, 0, 0});
    side(map.goals[i], x, y);
    c.disc(x, y, 4, {210, 0, 0});
  }
  c.write(png_path);
}

}  // namespace dtppo::cli
