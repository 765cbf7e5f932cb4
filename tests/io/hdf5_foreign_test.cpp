// Files written by other HDF5 writers (as h5py does: variable-length strings, int64 scalars),
// made here with the HDF5 C API directly.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cstdint>
#include <string>

#include "io/hdf5.h"
#include "tests/io/test_util.h"

namespace surfsup::io {
namespace {

using testing::expect_error;
using testing::TempDir;

void write_vlen_string(hid_t loc, const char* name, const char* text, bool attribute) {
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, H5T_VARIABLE);
  H5Tset_cset(type, H5T_CSET_UTF8);
  const hid_t space = H5Screate(H5S_SCALAR);
  if (attribute) {
    const hid_t a = H5Acreate2(loc, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(a, type, &text);
    H5Aclose(a);
  } else {
    const hid_t d = H5Dcreate2(loc, name, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Dwrite(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, &text);
    H5Dclose(d);
  }
  H5Sclose(space);
  H5Tclose(type);
}

void write_scalar_attr(hid_t loc, const char* name, hid_t file_type, hid_t memory_type, const void* value) {
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate2(loc, name, file_type, space, H5P_DEFAULT, H5P_DEFAULT);
  H5Awrite(a, memory_type, value);
  H5Aclose(a);
  H5Sclose(space);
}

TEST(Hdf5Foreign, VariableLengthStringsAndOtherIntegerWidthsAreRead) {
  TempDir dir;
  const std::string path = (dir / "py.h5").string();
  const hid_t file = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  write_vlen_string(file, "schema", "surfsup.foreign", true);
  const std::int64_t version = 4;
  write_scalar_attr(file, "schema_version", H5T_STD_I64LE, H5T_NATIVE_INT64, &version);
  const std::uint64_t huge = std::uint64_t{1} << 63;
  write_scalar_attr(file, "huge", H5T_STD_U64LE, H5T_NATIVE_UINT64, &huge);
  const float f = 0.5f;
  write_scalar_attr(file, "half", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, &f);
  write_vlen_string(file, "config", "[model]\nlatent = 128\n", false);
  ASSERT_GE(H5Fclose(file), 0);

  // No surfsup integrity header (io/hdf5_integrity.h): refused unless the caller opts in.
  expect_error([&] { H5File::open(dir / "py.h5", "surfsup.foreign", 4); },
               {"py.h5", "no surfsup integrity header", "surfsup upgrade-h5"});
  const H5File h = H5File::open(dir / "py.h5", "surfsup.foreign", 4, Integrity::kIfPresent);
  EXPECT_EQ(h.schema(), "surfsup.foreign");
  EXPECT_EQ(h.read_string("config"), "[model]\nlatent = 128\n");
  EXPECT_EQ(h.get_attr<double>("half"), 0.5);
  expect_error([&] { h.get_attr<std::int64_t>("huge"); }, {"py.h5:/", "'huge'", "out of range for int64"});
}

}  // namespace
}  // namespace surfsup::io
