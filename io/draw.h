#pragma once
// Drawing primitives on io::Image shared by the plots (io/plot.h, io/heat_map.h): rectangles,
// lines, text (stb_easy_font) and round axis ticks. Everything clips to the image.
#include <string>
#include <vector>

#include "io/png.h"

namespace surfsup::io::draw {

inline constexpr Rgb kBlack{30, 30, 30}, kGrid{225, 225, 225}, kWhite{255, 255, 255};

// Fills columns [x0, x1) of rows [y0, y1).
void fill_rect(Image& img, int x0, int y0, int x1, int y1, Rgb c);
// The outline of [x0, x1) x [y0, y1), `thick` pixels wide, inside the rectangle.
void outline_rect(Image& img, int x0, int y0, int x1, int y1, Rgb c, int thick = 2);
// A line from (x0, y0) to (x1, y1) of `thick` pixels.
void line(Image& img, double x0, double y0, double x1, double y1, Rgb c, int thick = 2);
// Text with its top-left corner at (x, y), scaled by `s` (one stb_easy_font pixel = s pixels).
void text(Image& img, int x, int y, const std::string& t, Rgb c, int s = 2);
int text_width(const std::string& t, int s = 2);
// The images side by side, `columns` to a row and as many rows as needed, each in a cell the size
// of tiles[0] (larger tiles are clipped, smaller ones padded white). A 1 x 1 white image if empty.
Image tile(const std::vector<Image>& tiles, int columns);
// About five round values (1, 2, 2.5 or 5 times a power of ten apart) covering [lo, hi].
std::vector<double> ticks(double lo, double hi);

}  // namespace surfsup::io::draw
