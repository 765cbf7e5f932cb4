#include "io/zip_archive.h"

#include <fstream>

#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/io/test_util.h"
#include "tests/io/zip_fixture.h"

namespace surfsup::io {
namespace {

using testing::expect_error;

TEST(ZipArchive, ReadsStoredAndDeflatedEntries) {
  const testing::TempDir dir;
  std::string big;
  for (int i = 0; i < 100000; ++i) big += static_cast<char>('a' + i % 7);
  test::write_zip(dir / "entries.zip", {{"a.txt", "hello", false}, {"dir/", "", false}, {"dir/big.obj", big, true}});
  const ZipArchive z(dir / "entries.zip");
  EXPECT_EQ(z.names(), (std::vector<std::string>{"a.txt", "dir/", "dir/big.obj"}));
  EXPECT_TRUE(z.contains("dir/big.obj"));
  EXPECT_FALSE(z.contains("big.obj"));
  EXPECT_EQ(z.read("a.txt"), "hello");
  EXPECT_EQ(z.read("dir/big.obj"), big);
  expect_error([&] { z.read("nope.obj"); }, {"entries.zip", "no entry 'nope.obj'"});
  expect_error([&] { z.read("dir/big.obj", 1000); }, {"100000 bytes uncompressed, more than the 1000 allowed"});
}

TEST(ZipArchive, RefusesWhatIsNotAnArchive) {
  const testing::TempDir dir;
  std::ofstream(dir / "not.zip") << "this is not a zip archive";
  expect_error([&] { ZipArchive z(dir / "not.zip"); }, {"not.zip: cannot open as a ZIP archive"});
  expect_error([&] { ZipArchive z(dir / "missing.zip"); }, {"missing.zip: cannot open as a ZIP archive"});
}

// A stored entry whose bytes were changed after it was written: its CRC-32 no longer matches.
TEST(ZipArchive, RefusesAnEntryWhoseChecksumDoesNotMatch) {
  const testing::TempDir dir;
  test::write_zip(dir / "corrupt.zip", {{"model.obj", std::string(4096, 'x'), false}});
  std::string bytes;
  {
    std::ifstream in(dir / "corrupt.zip", std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  const auto at = bytes.find(std::string(64, 'x'));
  ASSERT_NE(at, std::string::npos);
  bytes[at + 100] = 'y';
  std::ofstream(dir / "corrupt.zip", std::ios::binary) << bytes;
  const ZipArchive z(dir / "corrupt.zip");
  expect_error([&] { z.read("model.obj"); }, {"corrupt.zip: entry 'model.obj'", "CRC"});
}

}  // namespace
}  // namespace surfsup::io
