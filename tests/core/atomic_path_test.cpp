// AtomicPath: nothing appears at the target until commit(); an abandoned write leaves nothing.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/atomic_path.h"
#include "core/error.h"

namespace surfsup {
namespace {
namespace fs = std::filesystem;

fs::path fresh_dir(const char* name) {
  fs::path d = fs::temp_directory_path() / (std::string("surfsup_core_") + name);
  fs::remove_all(d);
  return d;
}

TEST(AtomicPath, TargetAppearsOnlyOnCommit) {
  const fs::path dir = fresh_dir("commit");
  const fs::path target = dir / "sub" / "out.txt";
  {
    AtomicPath a(target);
    std::ofstream(a.temp()) << "hello";
    EXPECT_FALSE(fs::exists(target));
    EXPECT_EQ(a.temp().parent_path(), target.parent_path());
    a.commit();
  }
  EXPECT_EQ(read_file(target), "hello");
  fs::remove_all(dir);
}

TEST(AtomicPath, AbandonedWriteLeavesNoFileAndKeepsTheOldOne) {
  const fs::path dir = fresh_dir("abandon");
  const fs::path target = dir / "out.txt";
  write_file_atomic(target, "old");
  {
    AtomicPath a(target);
    std::ofstream(a.temp()) << "half-writ";
  }
  EXPECT_EQ(read_file(target), "old");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
  fs::remove_all(dir);
}

TEST(AtomicPath, CommitWithoutWritingIsAnError) {
  const fs::path dir = fresh_dir("nothing");
  AtomicPath a(dir / "x");
  EXPECT_THROW(a.commit(), Error);
  fs::remove_all(dir);
}

TEST(ReadFile, MissingFileNamesIt) {
  try {
    read_file("/nonexistent/surfsup.txt");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/surfsup.txt"), std::string::npos);
  }
}

}  // namespace
}  // namespace surfsup
