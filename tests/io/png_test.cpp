#include "io/png.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "core/atomic_path.h"
#include "tests/io/test_util.h"

namespace surfsup::io {
namespace {

namespace fs = std::filesystem;
using testing::expect_error;
using testing::TempDir;

TEST(Png, RoundTrip) {
  TempDir dir;
  Image image(7, 5, {10, 20, 30});
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x)
      if ((x + y) % 3 == 0) image.set(x, y, {static_cast<std::uint8_t>(30 * x), static_cast<std::uint8_t>(50 * y), 255});
  write_png(dir / "i.png", image);
  EXPECT_EQ(read_file(dir / "i.png").substr(1, 3), "PNG");
  const Image r = read_png(dir / "i.png");
  EXPECT_EQ(r.width, 7);
  EXPECT_EQ(r.height, 5);
  EXPECT_EQ(r.rgb, image.rgb);
  EXPECT_EQ(r.at(3, 0), (Rgb{90, 0, 255}));  // row 0 is the top row
  EXPECT_EQ(r.at(1, 0), (Rgb{10, 20, 30}));
}

TEST(Png, PixelAccessIsChecked) {
  Image image(2, 3);
  EXPECT_EQ(image.rgb.size(), 18u);
  image.set(1, 2, {1, 2, 3});
  EXPECT_EQ(image.rgb[15], 1);
  expect_error([&] { image.at(2, 0); }, {"(2, 0)", "2 x 3"});
  expect_error([&] { image.set(0, -1, {}); }, {"(0, -1)"});
  expect_error([] { Image(-1, 2); }, {"-1 x 2"});
}

TEST(Png, InvalidImagesAndFilesAreErrors) {
  TempDir dir;
  Image bad(4, 4);
  bad.rgb.pop_back();
  expect_error([&] { write_png(dir / "bad.png", bad); }, {"bad.png", "47 bytes", "3 x 4 x 4"});
  expect_error([&] { write_png(dir / "empty.png", Image()); }, {"empty.png", "empty image"});
  EXPECT_TRUE(fs::is_empty(dir.path()));
  write_file_atomic(dir / "text.png", "not a png");
  expect_error([&] { read_png(dir / "text.png"); }, {"text.png", "cannot decode PNG"});
  expect_error([&] { read_png(dir / "none.png"); }, {"none.png"});
}

}  // namespace
}  // namespace surfsup::io
