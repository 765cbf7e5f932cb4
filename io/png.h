#pragma once
// 8-bit RGB images and PNG files (stb_image_write / stb_image).
#include <array>
#include <cstdint>
#include <filesystem>
#include <vector>

namespace surfsup::io {

using Rgb = std::array<std::uint8_t, 3>;

struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;  // row-major, top row first, 3 bytes (r, g, b) per pixel

  Image() = default;
  // width x height pixels of `fill`. Error unless width, height >= 0.
  Image(int width, int height, Rgb fill = {0, 0, 0});

  // Pixel at column x (0 = left), row y (0 = top). Error if outside the image.
  Rgb at(int x, int y) const;
  void set(int x, int y, Rgb color);
};

// Writes `image` as an 8-bit RGB PNG, atomically (an existing file is replaced). Error if the
// image is empty or rgb.size() != 3 * width * height.
void write_png(const std::filesystem::path& path, const Image& image);
// Reads any PNG stb_image decodes, converted to 8-bit RGB. Error naming the file otherwise.
Image read_png(const std::filesystem::path& path);

}  // namespace surfsup::io
