#pragma once
// Line plots as PNG-ready images (training curves, convergence, validation against data):
// axes with ticks and labels, several series as lines and/or markers, a legend. Text is drawn
// with stb_easy_font. Not a general plotting library: just what a result page needs.
#include <string>
#include <vector>

#include "io/png.h"

namespace surfsup::io {

struct PlotSeries {
  std::string label;
  std::vector<double> x, y;  // same length; non-finite points are skipped
  Rgb color{31, 119, 180};
  bool line = true;
  bool markers = false;
};

struct PlotOptions {
  int width = 800;
  int height = 520;
  std::string title, x_label, y_label;
  bool log_y = false;  // log10 axis for y (values <= 0 skipped)
};

// The label of a log10 axis tick at exponent t: plain values from 0.001 to 1000 ("0.1", "1",
// "1.78", "100"), powers of ten as 1eN outside that range ("1e-5"), other values to 3 digits.
std::string log_tick_label(double t);

// Throws Error if there is nothing finite to plot or a series' x and y differ in length.
Image line_plot(const std::vector<PlotSeries>& series, const PlotOptions& options);

}  // namespace surfsup::io
