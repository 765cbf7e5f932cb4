#pragma once
// Heat maps as PNG-ready images (design landscapes): a grid of cells coloured by value (viridis),
// a colour bar, axis ticks at the cells' coordinates, optional arrows per cell (e.g. gradients)
// and outlined cells (e.g. the best design). Not a general plotting library.
#include <array>
#include <string>
#include <vector>

#include "io/png.h"

namespace surfsup::io {

struct HeatMap {
  int nx = 0, ny = 0;          // cells along x (columns) and y (rows, y up)
  std::vector<double> values;  // nx * ny, index iy * nx + ix; non-finite = no value (grey)
  double x_lo = 0, x_hi = 1;   // the coordinates of the first and last column's centres
  double y_lo = 0, y_hi = 1;   // of the first (bottom) and last (top) row's centres
  // Empty, or nx * ny directions in cell units (dx, dy), drawn from each cell's centre, scaled
  // together so that the 80th percentile of their lengths is `arrow_cells` cells long (longer
  // ones are clipped to that length); non-finite ones are skipped.
  std::vector<std::array<double, 2>> arrows;
  double arrow_cells = 0.45;
  struct Outline {
    int cell;  // iy * nx + ix
    Rgb color;
  };
  std::vector<Outline> outlines;  // each drawn 3 px inside the one before it
  std::string title, x_label, y_label, value_label;
};

// The viridis colour of t in [0, 1] (clamped; NaN gives grey).
Rgb viridis(double t);

// Throws Error if nx, ny < 1, values.size() != nx * ny or arrows.size() is neither 0 nor nx * ny.
// All values non-finite gives an image with the grid in grey and the note "no values".
Image heat_map(const HeatMap& map, int width = 560, int height = 480);

// Images placed left to right on white, tops aligned. Error if `images` is empty.
Image side_by_side(const std::vector<Image>& images);

}  // namespace surfsup::io
