#include "sim_render.h"

#include <png.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <stdexcept>

namespace dtppo::cli {
namespace {

struct Rgb {
  std::uint8_t r, g, b;
};

// A tiny RGB canvas with a world-to-pixel mapping per view.
class Canvas {
 public:
  Canvas(int w, int h) : w_(w), h_(h), px_(static_cast<size_t>(w) * h * 3, 255) {}
  void set(int x, int y, Rgb c) {
    if (x < 0 || y < 0 || x >= w_ || y >= h_) return;
    auto* p = &px_[(static_cast<size_t>(y) * w_ + x) * 3];
    p[0] = c.r, p[1] = c.g, p[2] = c.b;
  }
  void rect(int x0, int y0, int x1, int y1, Rgb c) {
    for (int y = std::min(y0, y1); y <= std::max(y0, y1); ++y)
      for (int x = std::min(x0, x1); x <= std::max(x0, x1); ++x) set(x, y, c);
  }
  void disc(double cx, double cy, double r, Rgb c) {
    for (int y = static_cast<int>(cy - r) - 1; y <= static_cast<int>(cy + r) + 1; ++y)
      for (int x = static_cast<int>(cx - r) - 1; x <= static_cast<int>(cx + r) + 1; ++x)
        if ((x + 0.5 - cx) * (x + 0.5 - cx) + (y + 0.5 - cy) * (y + 0.5 - cy) <= r * r) set(x, y, c);
  }
  void line(double x0, double y0, double x1, double y1, Rgb c, int dash = 0) {
    const int n = std::max(1, static_cast<int>(std::max(std::fabs(x1 - x0), std::fabs(y1 - y0))));
    for (int i = 0; i <= n; ++i) {
      if (dash > 0 && (i / dash) % 2 == 1) continue;
      const double t = static_cast<double>(i) / n;
      set(static_cast<int>(x0 + t * (x1 - x0)), static_cast<int>(y0 + t * (y1 - y0)), c);
    }
  }
  void frame(int x0, int y0, int x1, int y1, Rgb c) {
    line(x0, y0, x1, y0, c), line(x1, y0, x1, y1, c), line(x1, y1, x0, y1, c), line(x0, y1, x0, y0, c);
  }
  void write(const std::string& path) const {
    png_image img;
    std::memset(&img, 0, sizeof img);
    img.version = PNG_IMAGE_VERSION;
    img.width = static_cast<png_uint_32>(w_);
    img.height = static_cast<png_uint_32>(h_);
    img.format = PNG_FORMAT_RGB;
    if (!png_image_write_to_file(&img, path.c_str(), 0, px_.data(), 0, nullptr))
      throw std::runtime_error("cannot write PNG '" + path + "': " + img.message);
  }

 private:
  int w_, h_;
  std::vector<std::uint8_t> px_;
};

Rgb shade(double t, bool floating) {  // t: top height / arena height
  const auto v = static_cast<std::uint8_t>(210 - 130 * std::clamp(t, 0.0, 1.0));
  return floating ? Rgb{v, v, static_cast<std::uint8_t>(std::min(255, v + 40))} : Rgb{v, v, v};
}

const Rgb kPalette[] = {{31, 119, 180}, {255, 127, 14},  {44, 160, 44},  {148, 103, 189},
                        {140, 86, 75},  {227, 119, 194}, {23, 190, 207}, {188, 189, 34}};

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
    const Rgb col = kPalette[k % (sizeof kPalette / sizeof kPalette[0])];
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
