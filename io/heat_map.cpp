#include "io/heat_map.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "core/error.h"
#include "io/draw.h"

namespace surfsup::io {

Rgb viridis(double t) {
  // Matplotlib's viridis at nine evenly spaced points, interpolated linearly.
  static constexpr double kStops[9][3] = {{68, 1, 84},    {71, 44, 122},   {59, 81, 139},  {44, 113, 142}, {33, 144, 141},
                                          {39, 173, 129}, {92, 200, 99},   {170, 220, 50}, {253, 231, 37}};
  if (!std::isfinite(t)) return {190, 190, 190};
  t = std::clamp(t, 0.0, 1.0) * 8.0;
  const int i = std::min(7, static_cast<int>(t));
  const double f = t - i;
  Rgb c;
  for (int k = 0; k < 3; ++k) c[static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(std::lround(kStops[i][k] + f * (kStops[i + 1][k] - kStops[i][k])));
  return c;
}

Image heat_map(const HeatMap& m, int width, int height) {
  using namespace draw;
  if (m.nx < 1 || m.ny < 1) fail("heat map '{}': {} x {} cells (need at least 1 x 1)", m.title, m.nx, m.ny);
  const auto cells = static_cast<std::size_t>(m.nx) * static_cast<std::size_t>(m.ny);
  if (m.values.size() != cells) fail("heat map '{}': {} values for {} cells", m.title, m.values.size(), cells);
  if (!m.arrows.empty() && m.arrows.size() != cells) fail("heat map '{}': {} arrows for {} cells", m.title, m.arrows.size(), cells);
  double lo = INFINITY, hi = -INFINITY;
  for (double v : m.values)
    if (std::isfinite(v)) {
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  const bool any = lo <= hi;
  if (any && hi - lo < 1e-300) hi = lo + 1;

  Image img(width, height, kWhite);
  const int left = 80, right = width - 110, top = 46, bottom = height - 60;
  const double cw = static_cast<double>(right - left) / m.nx, ch = static_cast<double>(bottom - top) / m.ny;
  const auto cell_x0 = [&](int ix) { return left + static_cast<int>(std::lround(ix * cw)); };
  const auto cell_y0 = [&](int iy) { return bottom - static_cast<int>(std::lround((iy + 1) * ch)); };  // row 0 at the bottom
  for (int iy = 0; iy < m.ny; ++iy)
    for (int ix = 0; ix < m.nx; ++ix) {
      const double v = m.values[static_cast<std::size_t>(iy * m.nx + ix)];
      fill_rect(img, cell_x0(ix), cell_y0(iy), cell_x0(ix + 1), cell_y0(iy - 1), any ? viridis((v - lo) / (hi - lo)) : viridis(NAN));
    }
  for (std::size_t k = 0; k < m.outlines.size(); ++k) {
    const auto& o = m.outlines[k];
    if (o.cell < 0 || o.cell >= static_cast<int>(cells)) continue;
    const int ix = o.cell % m.nx, iy = o.cell / m.nx;
    const int in = 3 * static_cast<int>(k);  // later outlines inside earlier ones: both stay visible
    outline_rect(img, cell_x0(ix) + in, cell_y0(iy) + in, cell_x0(ix + 1) - in, cell_y0(iy - 1) - in, o.color, 3);
  }
  if (!m.arrows.empty()) {
    // Scaled by the 80th percentile of the lengths, longer ones clipped to that length: one steep
    // cell must not shrink every other arrow to a dot.
    std::vector<double> lengths;
    for (const auto& a : m.arrows)
      if (std::isfinite(a[0]) && std::isfinite(a[1])) lengths.push_back(std::hypot(a[0], a[1]));
    double ref = 0;
    if (!lengths.empty()) {
      auto at = lengths.begin() + static_cast<std::ptrdiff_t>(0.8 * static_cast<double>(lengths.size() - 1));
      std::nth_element(lengths.begin(), at, lengths.end());
      ref = *at > 0 ? *at : *std::max_element(lengths.begin(), lengths.end());
    }
    if (ref > 0) {
      for (std::size_t c = 0; c < cells; ++c) {
        const auto& a = m.arrows[c];
        if (!std::isfinite(a[0]) || !std::isfinite(a[1])) continue;
        const int ix = static_cast<int>(c) % m.nx, iy = static_cast<int>(c) / m.nx;
        const double x0 = left + (ix + 0.5) * cw, y0 = bottom - (iy + 0.5) * ch;
        const double k = m.arrow_cells / std::max(ref, std::hypot(a[0], a[1]));
        const double dx = a[0] * k * cw, dy = -a[1] * k * ch;  // image y grows downwards
        const double len = std::hypot(dx, dy);
        if (len < 1.0) {
          fill_rect(img, static_cast<int>(x0) - 1, static_cast<int>(y0) - 1, static_cast<int>(x0) + 2, static_cast<int>(y0) + 2, kWhite);
          continue;
        }
        line(img, x0, y0, x0 + dx, y0 + dy, kWhite, 2);
        // The head: two strokes at +-150 degrees from the shaft, a third of its length (at most 8 px).
        const double hl = std::min(8.0, len / 3), ux = dx / len, uy = dy / len;
        for (double s : {1.0, -1.0}) {
          const double c30 = std::cos(2.618), s30 = s * std::sin(2.618);
          line(img, x0 + dx, y0 + dy, x0 + dx + hl * (c30 * ux - s30 * uy), y0 + dy + hl * (s30 * ux + c30 * uy), kWhite, 2);
        }
      }
    }
  }
  outline_rect(img, left - 2, top - 2, right + 2, bottom + 2, kBlack, 2);

  // Axis ticks at the cells' coordinates: at most about eight labels per axis, and on x no closer
  // than the widest label plus a gap (a fine grid's labels would otherwise run together).
  const auto label = [](double v) { return fmt::format("{:.3g}", v); };
  const auto x_at = [&m](int ix) { return m.nx == 1 ? m.x_lo : m.x_lo + (m.x_hi - m.x_lo) * ix / (m.nx - 1); };
  int widest = 0;
  for (int ix = 0; ix < m.nx; ++ix) widest = std::max(widest, text_width(label(x_at(ix))));
  const int xstep = std::max({1, (m.nx + 7) / 8, static_cast<int>(std::ceil((widest + 12) / cw))});
  const int ystep = std::max(1, (m.ny + 7) / 8);
  for (int ix = 0; ix < m.nx; ix += xstep) {
    const double v = x_at(ix);
    const std::string l = label(v);
    const int x = static_cast<int>(left + (ix + 0.5) * cw);
    line(img, x, bottom + 2, x, bottom + 7, kBlack, 2);
    text(img, std::clamp(x - text_width(l) / 2, 0, width - text_width(l)), bottom + 10, l, kBlack);
  }
  for (int iy = 0; iy < m.ny; iy += ystep) {
    const double v = m.ny == 1 ? m.y_lo : m.y_lo + (m.y_hi - m.y_lo) * iy / (m.ny - 1);
    const std::string l = label(v);
    const int y = static_cast<int>(bottom - (iy + 0.5) * ch);
    line(img, left - 7, y, left - 2, y, kBlack, 2);
    text(img, std::max(0, left - 10 - text_width(l)), y - 7, l, kBlack);
  }
  text(img, std::max(0, (left + right - text_width(m.title)) / 2), 8, m.title, kBlack);
  text(img, (left + right - text_width(m.x_label)) / 2, height - 26, m.x_label, kBlack);
  text(img, 4, top - 22, m.y_label, kBlack);

  // Colour bar.
  const int bx0 = right + 18, bx1 = right + 36;
  if (any) {
    for (int y = top; y < bottom; ++y) fill_rect(img, bx0, y, bx1, y + 1, viridis(static_cast<double>(bottom - 1 - y) / (bottom - 1 - top)));
    for (double t : ticks(lo, hi)) {
      const int y = static_cast<int>(bottom - 1 - (t - lo) / (hi - lo) * (bottom - 1 - top));
      line(img, bx1, y, bx1 + 4, y, kBlack, 2);
      text(img, bx1 + 6, y - 7, fmt::format("{:g}", t), kBlack, 1);
    }
    text(img, bx0 - 10, bottom + 10, m.value_label, kBlack, 1);
  } else {
    text(img, left + 10, top + 10, "no values", kBlack);
  }
  return img;
}

Image side_by_side(const std::vector<Image>& images) {
  if (images.empty()) fail("side_by_side: no images");
  int w = 0, h = 0;
  for (const Image& i : images) {
    w += i.width;
    h = std::max(h, i.height);
  }
  Image out(w, h, draw::kWhite);
  int x0 = 0;
  for (const Image& i : images) {
    for (int y = 0; y < i.height; ++y)
      std::copy_n(i.rgb.begin() + static_cast<std::ptrdiff_t>(3 * y * i.width), 3 * i.width,
                  out.rgb.begin() + static_cast<std::ptrdiff_t>(3 * (y * w + x0)));
    x0 += i.width;
  }
  return out;
}

}  // namespace surfsup::io
