// line_plot: series land where their data says, with their colours; bad input is an Error.
#include <gtest/gtest.h>

#include "core/error.h"
#include "io/plot.h"

namespace surfsup::io {
namespace {

int count_color(const Image& img, Rgb c, int x0, int x1) {
  int n = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = x0; x < x1; ++x) n += img.at(x, y) == c;
  return n;
}

TEST(LinePlot, DrawsEachSeriesInItsColourAcrossTheAxes) {
  PlotSeries a{"rising", {0, 1, 2, 3}, {0, 1, 2, 3}, {200, 0, 0}, true, false};
  PlotSeries b{"points", {0.5, 2.5}, {2.0, 0.5}, {0, 0, 200}, false, true};
  const Image img = line_plot({a, b}, {640, 400, "title", "x", "y", false});
  EXPECT_EQ(img.width, 640);
  EXPECT_GT(count_color(img, a.color, 0, 320), 100);    // the line crosses the left half...
  EXPECT_GT(count_color(img, a.color, 320, 640), 100);  // ...and the right half
  EXPECT_GT(count_color(img, b.color, 0, 640), 2 * 60);  // two 9x9 markers (+ the legend swatch)
  // A rising line: its pixels on the left sit lower in the image than on the right.
  double yl = 0, yr = 0;
  int nl = 0, nr = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 100; x < 600; ++x)
      if (img.at(x, y) == a.color) (x < 300 ? (yl += y, ++nl) : (yr += y, ++nr));
  EXPECT_GT(yl / nl, yr / nr);
}

TEST(LinePlot, RejectsMismatchedOrEmptySeries) {
  EXPECT_THROW(line_plot({PlotSeries{"bad", {1, 2}, {1}, {}, true, false}}, {}), Error);
  EXPECT_THROW(line_plot({PlotSeries{"nan", {NAN}, {1}, {}, true, false}}, {}), Error);
}

TEST(LogTickLabel, WritesDecadesNearOneAsPlainValuesAndFarOnesAsPowers) {
  EXPECT_EQ(log_tick_label(0.0), "1");  // not "1e0" beside "1.78"
  EXPECT_EQ(log_tick_label(-1.0), "0.1");
  EXPECT_EQ(log_tick_label(2.0), "100");
  EXPECT_EQ(log_tick_label(-3.0), "0.001");
  EXPECT_EQ(log_tick_label(3.0), "1000");
  EXPECT_EQ(log_tick_label(-4.0), "1e-4");
  EXPECT_EQ(log_tick_label(5.0), "1e5");
  EXPECT_EQ(log_tick_label(0.25), "1.78");
  EXPECT_EQ(log_tick_label(-0.2), "0.631");
}

}  // namespace
}  // namespace surfsup::io
