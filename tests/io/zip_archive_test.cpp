#include "io/zip_archive.h"

#include <fstream>

#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/io/zip_fixture.h"

namespace surfsup::io {
namespace {
namespace fs = std::filesystem;

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / "surfsup_zip_test";
  fs::create_directories(dir);
  return dir / name;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(ZipArchive, ReadsStoredAndDeflatedEntries) {
  const fs::path p = scratch("entries.zip");
  std::string big;
  for (int i = 0; i < 100000; ++i) big += static_cast<char>('a' + i % 7);
  test::write_zip(p, {{"a.txt", "hello", false}, {"dir/", "", false}, {"dir/big.obj", big, true}});
  const ZipArchive z(p);
  EXPECT_EQ(z.names(), (std::vector<std::string>{"a.txt", "dir/", "dir/big.obj"}));
  EXPECT_TRUE(z.contains("dir/big.obj"));
  EXPECT_FALSE(z.contains("big.obj"));
  EXPECT_EQ(z.read("a.txt"), "hello");
  EXPECT_EQ(z.read("dir/big.obj"), big);
  const std::string missing = error_of([&] { z.read("nope.obj"); });
  EXPECT_NE(missing.find("entries.zip"), std::string::npos) << missing;
  EXPECT_NE(missing.find("no entry 'nope.obj'"), std::string::npos) << missing;
  const std::string large = error_of([&] { z.read("dir/big.obj", 1000); });
  EXPECT_NE(large.find("100000 bytes uncompressed, more than the 1000 allowed"), std::string::npos) << large;
}

TEST(ZipArchive, RefusesWhatIsNotAnArchive) {
  const fs::path p = scratch("not.zip");
  std::ofstream(p) << "this is not a zip archive";
  const std::string e = error_of([&] { ZipArchive z(p); });
  EXPECT_NE(e.find("not.zip: cannot open as a ZIP archive"), std::string::npos) << e;
  EXPECT_NE(error_of([&] { ZipArchive z(scratch("missing.zip")); }).find("missing.zip"), std::string::npos);
}

// A stored entry whose bytes were changed after it was written: its CRC-32 no longer matches.
TEST(ZipArchive, RefusesAnEntryWhoseChecksumDoesNotMatch) {
  const fs::path p = scratch("corrupt.zip");
  const std::string payload(4096, 'x');
  test::write_zip(p, {{"model.obj", payload, false}});
  std::string bytes;
  {
    std::ifstream in(p, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  const auto at = bytes.find(std::string(64, 'x'));
  ASSERT_NE(at, std::string::npos);
  bytes[at + 100] = 'y';
  std::ofstream(p, std::ios::binary) << bytes;
  const ZipArchive z(p);
  const std::string e = error_of([&] { z.read("model.obj"); });
  EXPECT_NE(e.find("corrupt.zip: entry 'model.obj'"), std::string::npos) << e;
  EXPECT_NE(e.find("CRC"), std::string::npos) << e;
}

}  // namespace
}  // namespace surfsup::io
