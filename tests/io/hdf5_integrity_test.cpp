// The integrity header of surfsup's HDF5 files (io/hdf5_integrity.h): verified before libhdf5
// parses a byte, so damaged files are refused by surfsup's code; files without one are refused
// unless opted in, and upgrade-h5's add_integrity_header makes them readable.
#include "io/hdf5_integrity.h"

#include <gtest/gtest.h>
#include <hdf5.h>

#include <fstream>
#include <iterator>
#include <string>

#include "core/atomic_path.h"
#include "io/hdf5.h"
#include "tests/io/test_util.h"

namespace surfsup::io {
namespace {

using testing::expect_error;
using testing::TempDir;

std::filesystem::path write_sample(const std::filesystem::path& path) {
  H5File f = H5File::create(path, "surfsup.test", 2);
  f.write("m", Eigen::MatrixXd::Constant(30, 4, 0.25).eval());
  f.set_attr("note", std::string("kept"));
  f.commit();
  return path;
}

std::string bytes_of(const std::filesystem::path& path) { return read_file(path); }

void overwrite(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

TEST(Hdf5Integrity, WrittenFilesCarryAValidHeaderBeforeTheSuperblock) {
  TempDir dir;
  const auto path = write_sample(dir / "a.h5");
  EXPECT_EQ(verify_integrity(path), IntegrityStatus::kValid);
  const std::string b = bytes_of(path);
  EXPECT_EQ(b.substr(0, 16), "surfsup-h5-crc32");
  EXPECT_EQ(b.substr(kUserBlockBytes, 4), "\x89HDF");  // the superblock follows the block
  const H5File f = H5File::open(path, "surfsup.test", 2);
  EXPECT_EQ(f.read<Eigen::MatrixXd>("m")(29, 3), 0.25);
}

// Any changed, missing or extra byte after the header is refused before libhdf5 opens the file.
TEST(Hdf5Integrity, ChangedTruncatedOrExtendedFilesAreRefusedNamingTheFile) {
  TempDir dir;
  const auto path = write_sample(dir / "a.h5");
  const std::string good = bytes_of(path);
  for (const std::size_t at : {kUserBlockBytes, kUserBlockBytes + 100, good.size() / 2, good.size() - 1}) {
    std::string bad = good;
    bad[at] = static_cast<char>(bad[at] ^ 0x10);
    overwrite(path, bad);
    expect_error([&] { H5File::open(path, "surfsup.test", 2); }, {"a.h5", "corrupt file: its CRC-32"});
  }
  overwrite(path, good.substr(0, good.size() - 7));
  expect_error([&] { H5File::open(path, "surfsup.test", 2); }, {"a.h5", "truncated or extended"});
  overwrite(path, good + "x");
  expect_error([&] { H5File::open(path, "surfsup.test", 2, Integrity::kIfPresent); }, {"truncated or extended"});
  std::string future = good;
  future[16] = 7;  // header version 7
  overwrite(path, future);
  expect_error([&] { H5File::open(path, "surfsup.test", 2); }, {"integrity header version 7"});
  overwrite(path, good);
  EXPECT_NO_THROW(H5File::open(path, "surfsup.test", 2));
}

// A file without the header (an older surfsup's, h5py's): refused with the way out; after
// add_integrity_header (surfsup upgrade-h5) it opens and reads the same.
TEST(Hdf5Integrity, FilesWithoutAHeaderAreRefusedUntilUpgraded) {
  TempDir dir;
  const std::string path = (dir / "old.h5").string();
  // A plain HDF5 file (no user block) written with the C API, with the schema attributes.
  {
    const hid_t file = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    ASSERT_GE(file, 0);
    const hid_t type = H5Tcopy(H5T_C_S1);
    const char schema[] = "surfsup.test";
    H5Tset_size(type, sizeof schema - 1);
    const hid_t space = H5Screate(H5S_SCALAR);
    hid_t a = H5Acreate2(file, "schema", type, space, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(a, type, schema);
    H5Aclose(a);
    const int version = 2;
    a = H5Acreate2(file, "schema_version", H5T_STD_I32LE, space, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(a, H5T_NATIVE_INT, &version);
    H5Aclose(a);
    H5Sclose(space);
    H5Tclose(type);
    H5Fclose(file);
  }
  EXPECT_EQ(verify_integrity(path), IntegrityStatus::kAbsent);
  expect_error([&] { H5File::open(path, "surfsup.test", 2); },
               {"old.h5", "no surfsup integrity header", "surfsup upgrade-h5"});
  EXPECT_NO_THROW(H5File::open(path, "surfsup.test", 2, Integrity::kIfPresent));
  add_integrity_header(path);
  EXPECT_EQ(verify_integrity(path), IntegrityStatus::kValid);
  const H5File f = H5File::open(path, "surfsup.test", 2);
  EXPECT_EQ(f.schema_version(), 2);
  expect_error([&] { add_integrity_header(path); }, {"old.h5", "already has an integrity header"});
  // Not HDF5 at all: no header is added, and open says what it is.
  overwrite(dir / "text.h5", "not an hdf5 file at all");
  expect_error([&] { add_integrity_header(dir / "text.h5"); }, {"text.h5", "does not start with the HDF5 signature"});
  expect_error([&] { H5File::open(dir / "text.h5", "surfsup.test", 2); }, {"text.h5", "not an HDF5 file"});
}

}  // namespace
}  // namespace surfsup::io
