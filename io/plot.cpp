#include "io/plot.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <stb/stb_easy_font.h>

#include "core/error.h"

namespace surfsup::io {
namespace {

constexpr Rgb kBlack{30, 30, 30}, kGrid{225, 225, 225};

void fill_rect(Image& img, int x0, int y0, int x1, int y1, Rgb c) {
  for (int y = std::max(0, y0); y < std::min(img.height, y1); ++y)
    for (int x = std::max(0, x0); x < std::min(img.width, x1); ++x) img.set(x, y, c);
}

// Text at (x, y) (top-left), scaled by `s`; stb_easy_font emits axis-aligned quads.
void text(Image& img, int x, int y, const std::string& t, Rgb c, int s = 2) {
  static thread_local std::vector<char> buf(1 << 16);
  const int quads = stb_easy_font_print(0, 0, const_cast<char*>(t.c_str()), nullptr, buf.data(), static_cast<int>(buf.size()));
  for (int q = 0; q < quads; ++q) {
    const float* v0 = reinterpret_cast<const float*>(buf.data() + q * 64);
    const float* v2 = reinterpret_cast<const float*>(buf.data() + q * 64 + 32);
    fill_rect(img, x + static_cast<int>(v0[0] * s), y + static_cast<int>(v0[1] * s), x + static_cast<int>(v2[0] * s),
              y + static_cast<int>(v2[1] * s), c);
  }
}
int text_width(const std::string& t, int s = 2) { return stb_easy_font_width(const_cast<char*>(t.c_str())) * s; }

void line(Image& img, double x0, double y0, double x1, double y1, Rgb c, int thick = 2) {
  const int n = static_cast<int>(std::max(std::abs(x1 - x0), std::abs(y1 - y0))) + 1;
  for (int i = 0; i <= n; ++i) {
    const double t = static_cast<double>(i) / n;
    const int x = static_cast<int>(std::lround(x0 + t * (x1 - x0))), y = static_cast<int>(std::lround(y0 + t * (y1 - y0)));
    fill_rect(img, x - thick / 2, y - thick / 2, x - thick / 2 + thick, y - thick / 2 + thick, c);
  }
}

// About five round tick values covering [lo, hi].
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

}  // namespace

std::string log_tick_label(double t) {
  // Ticks between decades as values (0.631, not 1e-0.2); decades far from 1 as 1eN.
  const bool decade = std::abs(t - std::round(t)) < 1e-9;
  if (decade && std::abs(std::round(t)) > 3) return fmt::format("1e{:g}", std::round(t));
  if (decade) return fmt::format("{:g}", std::pow(10.0, std::round(t)));
  return fmt::format("{:.3g}", std::pow(10.0, t));
}

Image line_plot(const std::vector<PlotSeries>& series, const PlotOptions& o) {
  double xlo = INFINITY, xhi = -INFINITY, ylo = INFINITY, yhi = -INFINITY;
  auto ty = [&](double y) { return o.log_y ? std::log10(y) : y; };
  for (const auto& s : series) {
    if (s.x.size() != s.y.size()) fail("plot: series '{}' has {} x and {} y values", s.label, s.x.size(), s.y.size());
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i]) || (o.log_y && s.y[i] <= 0)) continue;
      xlo = std::min(xlo, s.x[i]);
      xhi = std::max(xhi, s.x[i]);
      ylo = std::min(ylo, ty(s.y[i]));
      yhi = std::max(yhi, ty(s.y[i]));
    }
  }
  if (!(xlo <= xhi)) fail("plot '{}': no finite points", o.title);
  if (xhi - xlo < 1e-12) xhi = xlo + 1;
  if (yhi - ylo < 1e-12) yhi = ylo + 1;
  const double ypad = 0.05 * (yhi - ylo);
  ylo -= ypad;
  yhi += ypad;

  Image img(o.width, o.height, {255, 255, 255});
  const int left = 90, right = o.width - 20, top = 50, bottom = o.height - 60;
  auto px = [&](double x) { return left + (x - xlo) / (xhi - xlo) * (right - left); };
  auto py = [&](double y) { return bottom - (ty(y) - ylo) / (yhi - ylo) * (bottom - top); };
  auto py_raw = [&](double v) { return bottom - (v - ylo) / (yhi - ylo) * (bottom - top); };
  for (double t : ticks(xlo, xhi)) {
    line(img, px(t), top, px(t), bottom, kGrid, 1);
    const std::string l = fmt::format("{:g}", t);
    const int x = std::clamp(static_cast<int>(px(t)) - text_width(l) / 2, 0, std::max(0, o.width - text_width(l) - 2));
    text(img, x, bottom + 8, l, kBlack);
  }
  for (double t : ticks(ylo, yhi)) {
    line(img, left, py_raw(t), right, py_raw(t), kGrid, 1);
    const std::string l = o.log_y ? log_tick_label(t) : fmt::format("{:g}", t);
    text(img, left - 8 - text_width(l), static_cast<int>(py_raw(t)) - 7, l, kBlack);
  }
  line(img, left, bottom, right, bottom, kBlack, 2);
  line(img, left, top, left, bottom, kBlack, 2);
  text(img, (left + right - text_width(o.title)) / 2, 6, o.title, kBlack);
  text(img, (left + right - text_width(o.x_label)) / 2, o.height - 28, o.x_label, kBlack);
  text(img, left + 6, top - 22, o.y_label, kBlack);

  int legend_y = top + 10;
  for (const auto& s : series) {
    double prev_x = NAN, prev_y = NAN;
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i]) || (o.log_y && s.y[i] <= 0)) continue;
      const double x = px(s.x[i]), y = py(s.y[i]);
      if (s.line && std::isfinite(prev_x)) line(img, prev_x, prev_y, x, y, s.color, 2);
      if (s.markers) fill_rect(img, static_cast<int>(x) - 4, static_cast<int>(y) - 4, static_cast<int>(x) + 5, static_cast<int>(y) + 5, s.color);
      prev_x = x;
      prev_y = y;
    }
    if (!s.label.empty()) {
      fill_rect(img, right - 230, legend_y + 4, right - 205, legend_y + 10, s.color);
      text(img, right - 198, legend_y, s.label, kBlack);
      legend_y += 22;
    }
  }
  return img;
}

}  // namespace surfsup::io
