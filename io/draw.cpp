#include "io/draw.h"

#include <algorithm>
#include <cmath>

#include <stb/stb_easy_font.h>

namespace surfsup::io::draw {

void fill_rect(Image& img, int x0, int y0, int x1, int y1, Rgb c) {
  for (int y = std::max(0, y0); y < std::min(img.height, y1); ++y)
    for (int x = std::max(0, x0); x < std::min(img.width, x1); ++x) img.set(x, y, c);
}

void outline_rect(Image& img, int x0, int y0, int x1, int y1, Rgb c, int thick) {
  fill_rect(img, x0, y0, x1, y0 + thick, c);
  fill_rect(img, x0, y1 - thick, x1, y1, c);
  fill_rect(img, x0, y0, x0 + thick, y1, c);
  fill_rect(img, x1 - thick, y0, x1, y1, c);
}

// stb_easy_font emits axis-aligned quads.
void text(Image& img, int x, int y, const std::string& t, Rgb c, int s) {
  static thread_local std::vector<char> buf(1 << 16);
  const int quads = stb_easy_font_print(0, 0, const_cast<char*>(t.c_str()), nullptr, buf.data(), static_cast<int>(buf.size()));
  for (int q = 0; q < quads; ++q) {
    const float* v0 = reinterpret_cast<const float*>(buf.data() + q * 64);
    const float* v2 = reinterpret_cast<const float*>(buf.data() + q * 64 + 32);
    fill_rect(img, x + static_cast<int>(v0[0] * s), y + static_cast<int>(v0[1] * s), x + static_cast<int>(v2[0] * s),
              y + static_cast<int>(v2[1] * s), c);
  }
}

int text_width(const std::string& t, int s) { return stb_easy_font_width(const_cast<char*>(t.c_str())) * s; }

void line(Image& img, double x0, double y0, double x1, double y1, Rgb c, int thick) {
  const int n = static_cast<int>(std::max(std::abs(x1 - x0), std::abs(y1 - y0))) + 1;
  for (int i = 0; i <= n; ++i) {
    const double t = static_cast<double>(i) / n;
    const int x = static_cast<int>(std::lround(x0 + t * (x1 - x0))), y = static_cast<int>(std::lround(y0 + t * (y1 - y0)));
    fill_rect(img, x - thick / 2, y - thick / 2, x - thick / 2 + thick, y - thick / 2 + thick, c);
  }
}

std::vector<double> ticks(double lo, double hi) {
  const double span = hi - lo;
  const double raw = span / 5;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  std::vector<double> t;
  for (double v = std::ceil(lo / step) * step; v <= hi + 1e-9 * span; v += step) t.push_back(std::abs(v) < 1e-12 * step ? 0.0 : v);
  return t;
}

Image tile(const std::vector<Image>& tiles, int columns) {
  if (tiles.empty() || columns < 1) return Image(1, 1, kWhite);
  const int w = tiles[0].width, h = tiles[0].height;
  const int cols = std::min<int>(columns, static_cast<int>(tiles.size()));
  const int rows = (static_cast<int>(tiles.size()) + cols - 1) / cols;
  Image out(cols * w, rows * h, kWhite);
  for (std::size_t k = 0; k < tiles.size(); ++k) {
    const int x0 = static_cast<int>(k) % cols * w, y0 = static_cast<int>(k) / cols * h;
    for (int y = 0; y < std::min(h, tiles[k].height); ++y)
      for (int x = 0; x < std::min(w, tiles[k].width); ++x) out.set(x0 + x, y0 + y, tiles[k].at(x, y));
  }
  return out;
}

}  // namespace surfsup::io::draw
