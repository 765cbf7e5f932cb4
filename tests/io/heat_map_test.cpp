// Heat maps: cells coloured by value on viridis (lowest purple, highest yellow), missing values
// grey, arrows and outlines drawn, bad sizes refused; side_by_side keeps each image's pixels.
#include <cmath>

#include <gtest/gtest.h>

#include "core/error.h"
#include "io/heat_map.h"

namespace surfsup::io {
namespace {

// The layout heat_map uses for a 560 x 480 image: cells span x 80..450, y 46..420.
constexpr int kLeft = 80, kRight = 560 - 110, kTop = 46, kBottom = 480 - 60;

Rgb cell_centre(const Image& img, const HeatMap& m, int ix, int iy, double fx = 0.5, double fy = 0.5) {
  const double cw = static_cast<double>(kRight - kLeft) / m.nx, ch = static_cast<double>(kBottom - kTop) / m.ny;
  return img.at(static_cast<int>(kLeft + (ix + fx) * cw), static_cast<int>(kBottom - (iy + fy) * ch));
}

TEST(HeatMap, ColoursFollowTheValues) {
  HeatMap m;
  m.nx = 3;
  m.ny = 2;
  m.values = {0.0, 1.0, 2.0, 3.0, NAN, 5.0};  // bottom row 0 1 2, top row 3 - 5
  const Image img = heat_map(m);
  EXPECT_EQ(cell_centre(img, m, 0, 0), viridis(0.0));
  EXPECT_EQ(cell_centre(img, m, 2, 1), viridis(1.0));
  EXPECT_EQ(cell_centre(img, m, 1, 0), viridis(0.2));
  EXPECT_EQ(cell_centre(img, m, 1, 1), viridis(NAN));  // no value: grey
  EXPECT_EQ(viridis(0.0), (Rgb{68, 1, 84}));
  EXPECT_EQ(viridis(1.0), (Rgb{253, 231, 37}));
  EXPECT_EQ(viridis(-3.0), viridis(0.0));
}

TEST(HeatMap, ArrowsAndOutlines) {
  HeatMap m;
  m.nx = 2;
  m.ny = 1;
  m.values = {0.0, 1.0};
  m.arrows = {{1.0, 0.0}, {NAN, NAN}};
  m.outlines = {{1, {214, 39, 40}}};
  const Image img = heat_map(m);
  // The arrow from cell 0's centre to the right, 0.45 cells long: white at 0.8 of the cell's width.
  EXPECT_EQ(cell_centre(img, m, 0, 0, 0.8, 0.5), (Rgb{255, 255, 255}));
  EXPECT_EQ(cell_centre(img, m, 0, 0, 0.5, 0.8), viridis(0.0));
  // Cell 1 has no arrow, and its outline runs along its left edge.
  EXPECT_EQ(cell_centre(img, m, 1, 0, 0.8, 0.5), viridis(1.0));
  const double cw = static_cast<double>(kRight - kLeft) / 2;
  EXPECT_EQ(img.at(static_cast<int>(kLeft + cw) + 1, (kTop + kBottom) / 2), (Rgb{214, 39, 40}));
}

TEST(HeatMap, BadSizesAreRefused) {
  HeatMap m;
  m.nx = 2;
  m.ny = 2;
  m.values = {1, 2, 3};
  EXPECT_THROW(heat_map(m), Error);
  m.values = {1, 2, 3, 4};
  m.arrows = {{0, 0}};
  EXPECT_THROW(heat_map(m), Error);
  m.nx = 0;
  EXPECT_THROW(heat_map(m), Error);
  EXPECT_THROW(side_by_side({}), Error);
}

TEST(HeatMap, SideBySideKeepsEachImage) {
  const Image a(3, 2, {10, 20, 30}), b(2, 4, {40, 50, 60});
  const Image c = side_by_side({a, b});
  EXPECT_EQ(c.width, 5);
  EXPECT_EQ(c.height, 4);
  EXPECT_EQ(c.at(2, 1), (Rgb{10, 20, 30}));
  EXPECT_EQ(c.at(2, 3), (Rgb{255, 255, 255}));
  EXPECT_EQ(c.at(3, 3), (Rgb{40, 50, 60}));
}

}  // namespace
}  // namespace surfsup::io
