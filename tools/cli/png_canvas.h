// A tiny RGB canvas written to PNG (libpng's simplified API): pixels, rectangles,
// discs, lines, and text in a built-in 5x7 bitmap font. Used by `dtppo sim render`
// and `dtppo plot`. Drawing outside the canvas is clipped, never an error.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace dtppo::cli {

struct Rgb {
  std::uint8_t r, g, b;
};

inline bool operator==(Rgb a, Rgb b) {
  return a.r == b.r && a.g == b.g && a.b == b.b;
}
inline bool operator!=(Rgb a, Rgb b) {
  return !(a == b);
}

// Line colours for series k = 0, 1, ... (matplotlib's tab10 order, cycling after 8).
Rgb palette(std::size_t k);

class Canvas {
 public:
  Canvas(int w, int h, Rgb background = {255, 255, 255});
  int width() const { return w_; }
  int height() const { return h_; }

  void set(int x, int y, Rgb c);
  Rgb get(int x, int y) const;  // requires 0 <= x < width, 0 <= y < height
  // Filled, corners inclusive, in any order.
  void rect(int x0, int y0, int x1, int y1, Rgb c);
  void disc(double cx, double cy, double r, Rgb c);
  // dash > 0: on for `dash` pixels, off for `dash`. width > 1: a width x width pen.
  void line(double x0, double y0, double x1, double y1, Rgb c, int dash = 0, int width = 1);
  // The outline of a rectangle, corners inclusive.
  void frame(int x0, int y0, int x1, int y1, Rgb c);

  // One line of text with its top-left corner at (x, y). Each glyph is 5x7
  // pixels in a 6x8 cell, every font pixel drawn as scale x scale. Printable
  // ASCII; anything else is drawn as '?'.
  void text(int x, int y, const std::string& s, Rgb c, int scale = 1);
  static int text_width(const std::string& s, int scale = 1);  // the cells, less the last gap
  static int text_height(int scale = 1) { return 7 * scale; }

  // Throws std::runtime_error naming the path when the file cannot be written.
  void write(const std::string& path) const;

 private:
  int w_, h_;
  std::vector<std::uint8_t> px_;
};

}  // namespace dtppo::cli
