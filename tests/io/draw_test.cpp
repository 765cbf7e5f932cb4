#include "io/draw.h"

#include <gtest/gtest.h>

namespace surfsup::io {
namespace {

TEST(Draw, TilePlacesEachImageInItsCellRowByRow) {
  const Rgb red{200, 0, 0}, green{0, 200, 0}, blue{0, 0, 200};
  const std::vector<Image> tiles{Image(3, 2, red), Image(3, 2, green), Image(2, 1, blue)};
  const Image out = draw::tile(tiles, 2);
  ASSERT_EQ(out.width, 6);
  ASSERT_EQ(out.height, 4);
  EXPECT_EQ(out.at(0, 0), red);
  EXPECT_EQ(out.at(2, 1), red);
  EXPECT_EQ(out.at(3, 0), green);
  EXPECT_EQ(out.at(5, 1), green);
  EXPECT_EQ(out.at(0, 2), blue);  // the second row
  EXPECT_EQ(out.at(1, 2), blue);
  EXPECT_EQ(out.at(2, 2), draw::kWhite);  // a smaller tile is padded
  EXPECT_EQ(out.at(0, 3), draw::kWhite);
  EXPECT_EQ(out.at(4, 3), draw::kWhite);  // the empty cell
}

TEST(Draw, TileOfNothingIsOneWhitePixel) {
  const Image out = draw::tile({}, 3);
  EXPECT_EQ(out.width, 1);
  EXPECT_EQ(out.height, 1);
  EXPECT_EQ(out.at(0, 0), draw::kWhite);
}

}  // namespace
}  // namespace surfsup::io
