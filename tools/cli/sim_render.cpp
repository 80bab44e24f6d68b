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

void render_map_png(const sim::Map& map, const std::vector<DronePath>& paths, const std::string& png_path,
                    int s) {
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
  // Each view's point of p through `view`, as a lambda pair.
  auto both = [&](const Eigen::Vector3d& p, auto&& draw) {
    double x, y;
    top(p, x, y);
    draw(x, y);
    side(p, x, y);
    draw(x, y);
  };
  if (paths.empty()) {
    for (size_t i = 0; i < map.starts.size(); ++i) {
      double x0, y0, x1, y1;
      top(map.starts[i], x0, y0);
      top(map.goals[i], x1, y1);
      c.line(x0, y0, x1, y1, {170, 170, 170}, 4);
      side(map.starts[i], x0, y0);
      side(map.goals[i], x1, y1);
      c.line(x0, y0, x1, y1, {170, 170, 170}, 4);
    }
    for (size_t i = 0; i < map.starts.size(); ++i) {
      both(map.starts[i], [&](double x, double y) { c.disc(x, y, 4, {0, 160, 0}); });
      both(map.goals[i], [&](double x, double y) { c.disc(x, y, 4, {210, 0, 0}); });
    }
  }
  int contacts = 0;
  for (size_t k = 0; k < paths.size(); ++k) {
    const Rgb col = palette(k);
    const auto& p = paths[k].pos;
    for (size_t i = 1; i < p.size(); ++i) {
      double x0, y0, x1, y1;
      top(p[i - 1], x0, y0);
      top(p[i], x1, y1);
      c.line(x0, y0, x1, y1, col);
      side(p[i - 1], x0, y0);
      side(p[i], x1, y1);
      c.line(x0, y0, x1, y1, col);
    }
  }
  // Markers over every path: starts (green) and goals (red) with the drone's number in its colour, and
  // contacts as black crosses.
  for (size_t k = 0; k < paths.size(); ++k) {
    const Rgb col = palette(k);
    const DronePath& dp = paths[k];
    const std::string label = std::to_string(dp.drone);
    auto mark = [&](const Eigen::Vector3d& q, Rgb dot) {
      both(q, [&](double x, double y) {
        c.disc(x, y, 4, dot);
        c.text(static_cast<int>(x) + 6, static_cast<int>(y) - 10, label, col, 2);
      });
    };
    if (!dp.pos.empty()) mark(dp.pos.front(), {0, 160, 0});
    if (dp.has_goal) mark(dp.goal, {210, 0, 0});
    for (size_t i = 0; i < dp.pos.size() && i < dp.contact.size(); ++i) {
      if (!dp.contact[i]) continue;
      ++contacts;
      both(dp.pos[i], [&](double x, double y) {
        c.line(x - 5, y - 5, x + 5, y + 5, {0, 0, 0}, 0, 2);
        c.line(x - 5, y + 5, x + 5, y - 5, {0, 0, 0}, 0, 2);
      });
    }
  }
  if (!paths.empty()) {
    const std::string legend =
        "drone n: start (green) to goal (red); x = contact (" + std::to_string(contacts) + ")";
    c.text(m, 6, legend, {0, 0, 0}, 1);
  }
  c.write(png_path);
}

}  // namespace dtppo::cli
