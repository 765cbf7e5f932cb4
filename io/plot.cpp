#include "io/plot.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "core/error.h"
#include "io/draw.h"

namespace surfsup::io {

using draw::fill_rect;
using draw::kBlack;
using draw::kGrid;
using draw::line;
using draw::text;
using draw::text_width;
using draw::ticks;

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
