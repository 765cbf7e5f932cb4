#include "io/hdf5.h"
#include "io/hdf5_integrity.h"

#include <gtest/gtest.h>
#include <hdf5.h>

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "core/atomic_path.h"
#include "core/error.h"
#include "tests/io/test_util.h"

namespace surfsup::io {
namespace {

namespace fs = std::filesystem;
using testing::expect_error;
using testing::TempDir;

using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using RowMatrixXf = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using RowMatrixX3f = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;
using RowMatrixX3i = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;

constexpr const char* kSchema = "surfsup.test";

TEST(Hdf5, MatricesRoundTripWithRowMajorLayout) {
  TempDir dir;
  const Eigen::MatrixXf col_f = Eigen::MatrixXf::Random(3, 5);
  const RowMatrixXd row_d = RowMatrixXd::Random(4, 2);
  const Eigen::MatrixXi col_i = (Eigen::MatrixXi(2, 3) << 1, -2, 3, 4, 5, -6).finished();
  const Eigen::Matrix<std::int64_t, Eigen::Dynamic, Eigen::Dynamic> col_l =
      (Eigen::Matrix<std::int64_t, 2, 2>() << 1, 2, -(std::int64_t{1} << 40), 4).finished();
  const Eigen::Matrix<std::uint8_t, Eigen::Dynamic, Eigen::Dynamic> col_u8 =
      (Eigen::Matrix<std::uint8_t, 1, 3>() << 0, 128, 255).finished();
  const Eigen::ArrayXXd array = Eigen::ArrayXXd::Random(2, 7);
  const Eigen::Matrix3d fixed = Eigen::Matrix3d::Random();
  const RowMatrixX3i triangles = (RowMatrixX3i(2, 3) << 0, 1, 2, 2, 1, 3).finished();
  {
    H5File f = H5File::create(dir / "m.h5", kSchema, 1);
    f.write("col_f", col_f);
    f.write("row_d", row_d);
    f.write("col_i", col_i);
    f.write("col_l", col_l);
    f.write("col_u8", col_u8);
    f.write("array", array);
    f.write("fixed", fixed);
    f.write("triangles", triangles);
    f.write("block", col_f.topRightCorner(2, 3));  // an expression, not a plain matrix
    f.commit();
  }
  const H5File f = H5File::open(dir / "m.h5", kSchema, 1);
  EXPECT_EQ(f.dataset("col_f").shape(), (std::vector<std::size_t>{3, 5}));
  EXPECT_EQ(f.dataset("row_d").shape(), (std::vector<std::size_t>{4, 2}));
  // Reading into the other storage order checks that both write paths put rows on disk.
  EXPECT_EQ(f.read<RowMatrixXf>("col_f"), col_f);
  EXPECT_EQ(f.read<Eigen::MatrixXf>("col_f"), col_f);
  EXPECT_EQ(f.read<Eigen::MatrixXd>("row_d"), row_d);
  EXPECT_EQ(f.read<Eigen::MatrixXi>("col_i"), col_i);
  EXPECT_EQ((f.read<Eigen::Matrix<std::int64_t, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>("col_l")), col_l);
  EXPECT_EQ((f.read<Eigen::Matrix<std::uint8_t, Eigen::Dynamic, Eigen::Dynamic>>("col_u8")), col_u8);
  EXPECT_TRUE((f.read<Eigen::ArrayXXd>("array") == array).all());
  EXPECT_EQ(f.read<Eigen::Matrix3d>("fixed"), fixed);
  EXPECT_EQ(f.read<RowMatrixX3i>("triangles"), triangles);
  EXPECT_EQ(f.read<Eigen::MatrixXf>("block"), col_f.topRightCorner(2, 3));
  EXPECT_EQ(f.list(), (std::vector<std::string>{"array", "block", "col_f", "col_i", "col_l", "col_u8", "fixed",
                                                "row_d", "triangles"}));
}

TEST(Hdf5, VectorsRoundTrip) {
  TempDir dir;
  const Eigen::VectorXd vd = Eigen::VectorXd::LinSpaced(7, -1.0, 2.5);
  const Eigen::RowVectorXf vf = Eigen::RowVectorXf::Random(4);
  const Eigen::VectorXi vi = (Eigen::VectorXi(3) << 7, -8, 9).finished();
  const std::vector<float> sf{1.5f, -2.25f};
  const std::vector<double> sd{1e-300, 3.0, -0.0};
  const std::vector<int> si{1, -2, 3};
  const std::vector<std::int64_t> sl{std::int64_t{1} << 50, -5};
  const std::vector<std::uint8_t> su{0, 1, 255};
  {
    H5File f = H5File::create(dir / "v.h5", kSchema, 1);
    f.write("vd", vd);
    f.write("vf", vf);
    f.write("vi", vi);
    f.write("sf", sf);
    f.write("sd", sd);
    f.write("si", si);
    f.write("sl", sl);
    f.write("su", su);
    f.write("empty", std::vector<double>{});
    f.commit();
  }
  const H5File f = H5File::open(dir / "v.h5", kSchema, 1);
  EXPECT_EQ(f.dataset("vf").shape(), (std::vector<std::size_t>{4}));
  EXPECT_EQ(f.read<Eigen::VectorXd>("vd"), vd);
  EXPECT_EQ(f.read<Eigen::RowVectorXf>("vf"), vf);
  EXPECT_EQ(f.read<Eigen::VectorXf>("vf"), vf.transpose());
  EXPECT_EQ(f.read<Eigen::VectorXi>("vi"), vi);
  EXPECT_EQ(f.read<std::vector<float>>("sf"), sf);
  EXPECT_EQ(f.read<std::vector<double>>("sd"), sd);
  EXPECT_EQ(f.read<std::vector<int>>("si"), si);
  EXPECT_EQ(f.read<std::vector<std::int64_t>>("sl"), sl);
  EXPECT_EQ(f.read<std::vector<std::uint8_t>>("su"), su);
  EXPECT_EQ(f.read<std::vector<double>>("vd"), std::vector<double>(vd.begin(), vd.end()));
  EXPECT_TRUE(f.read<std::vector<double>>("empty").empty());
  EXPECT_EQ(f.dataset("empty").shape(), (std::vector<std::size_t>{0}));
}

TEST(Hdf5, Tensor3RoundTripPlainAndCompressed) {
  TempDir dir;
  const std::array<std::size_t, 3> small{2, 3, 3};
  const std::array<std::size_t, 3> large{60, 2000, 3};  // 1.4 MB: more than one chunk
  std::vector<float> a(2 * 3 * 3), b(60 * 2000 * 3);
  for (std::size_t i = 0; i < a.size(); ++i) a[i] = 0.5f * static_cast<float>(i);
  for (std::size_t i = 0; i < b.size(); ++i) b[i] = static_cast<float>(i % 977) * 1e-3f;
  {
    H5File f = H5File::create(dir / "t.h5", kSchema, 1);
    f.write_tensor3("small", a.data(), small);
    f.write_tensor3("large", b.data(), large, Compression::kGzip);
    f.write_tensor3("none", nullptr, {0, 5, 3}, Compression::kGzip);
    f.commit();
  }
  EXPECT_LT(fs::file_size(dir / "t.h5"), b.size() * sizeof(float) / 2);  // gzip did compress
  const H5File f = H5File::open(dir / "t.h5", kSchema, 1);
  const Tensor3f ra = f.read_tensor3("small");
  EXPECT_EQ(ra.dims, small);
  EXPECT_EQ(ra.data, a);
  const Tensor3f rb = f.read_tensor3("large");
  EXPECT_EQ(rb.dims, large);
  EXPECT_EQ(rb.data, b);
  const Tensor3f rn = f.read_tensor3("none");
  EXPECT_EQ(rn.dims, (std::array<std::size_t, 3>{0, 5, 3}));
  EXPECT_TRUE(rn.data.empty());
}

TEST(Hdf5, StringsRoundTrip) {
  TempDir dir;
  std::string toml;
  for (int i = 0; i < 5000; ++i) toml += fmt::format("[section_{}]\nkey = \"value {}\" # comment\n", i, i);
  const std::string unicode = "d\xc3\xa9j\xc3\xa0 vu \xe2\x80\x94 \xce\xbb";
  {
    H5File f = H5File::create(dir / "s.h5", kSchema, 1);
    f.write_string("toml", toml);
    f.write_string("unicode", unicode);
    f.write_string("empty", "");
    f.commit();
  }
  const H5File f = H5File::open(dir / "s.h5", kSchema, 1);
  EXPECT_GT(toml.size(), 200000u);
  EXPECT_EQ(f.read_string("toml"), toml);
  EXPECT_EQ(f.read_string("unicode"), unicode);
  EXPECT_EQ(f.read_string("empty"), "");
  expect_error([&] { f.read<std::vector<std::uint8_t>>("toml"); }, {"s.h5:/toml", "string", "uint8"});
  expect_error([&] { f.read_string("missing"); }, {"s.h5:/", "missing"});
}

TEST(Hdf5, AttributesOnFileGroupsAndDatasets) {
  TempDir dir;
  const std::int64_t big = std::int64_t{5} << 32;
  {
    H5File f = H5File::create(dir / "a.h5", kSchema, 3);
    f.set_attr("dt", 0.005);
    f.set_attr("steps", 400);
    f.set_attr("seed", big);
    f.set_attr("name", "funnel");
    f.set_attr("bounds", std::vector<double>{0.1, 0.2, 0.3});
    f.set_attr("nothing", std::vector<double>{});
    f.set_attr("blank", std::string());
    f.set_attr("steps", 500);  // replaces
    Group g = f.create_group("model");
    g.set_attr("latent", 128);
    Dataset ds = g.write("weights", Eigen::VectorXf::Ones(3));
    ds.set_attr("units", std::string("m"));
    ds.set_attr("scale", 2.5);
    f.commit();
  }
  const H5File f = H5File::open(dir / "a.h5", kSchema, 3);
  EXPECT_EQ(f.schema(), kSchema);
  EXPECT_EQ(f.schema_version(), 3);
  EXPECT_EQ(f.get_attr<std::string>("schema"), kSchema);
  EXPECT_EQ(f.get_attr<double>("dt"), 0.005);
  EXPECT_EQ(f.get_attr<int>("steps"), 500);
  EXPECT_EQ(f.get_attr<std::int64_t>("steps"), 500);
  EXPECT_EQ(f.get_attr<std::int64_t>("seed"), big);
  EXPECT_EQ(f.get_attr<std::string>("name"), "funnel");
  EXPECT_EQ(f.get_attr<std::vector<double>>("bounds"), (std::vector<double>{0.1, 0.2, 0.3}));
  EXPECT_TRUE(f.get_attr<std::vector<double>>("nothing").empty());
  EXPECT_EQ(f.get_attr<std::string>("blank"), "");
  EXPECT_EQ(f.root().get_attr<int>("steps"), 500);
  const Group g = f.group("model");
  EXPECT_EQ(g.get_attr<int>("latent"), 128);
  EXPECT_TRUE(g.has_attr("latent"));
  EXPECT_FALSE(g.has_attr("other"));
  const Dataset ds = g.dataset("weights");
  EXPECT_EQ(ds.get_attr<std::string>("units"), "m");
  EXPECT_EQ(ds.get_attr<double>("scale"), 2.5);

  expect_error([&] { f.get_attr<double>("missing"); }, {"a.h5:/", "'missing'", "missing"});
  expect_error([&] { f.get_attr<int>("name"); }, {"a.h5:/", "'name'", "string", "integer"});
  expect_error([&] { f.get_attr<double>("steps"); }, {"'steps'", "int32", "float64"});
  expect_error([&] { f.get_attr<std::string>("dt"); }, {"'dt'", "float64", "string"});
  expect_error([&] { f.get_attr<int>("seed"); }, {"'seed'", "out of range for int32"});
  expect_error([&] { f.get_attr<double>("bounds"); }, {"'bounds'", "shape [3]", "scalar"});
  expect_error([&] { f.get_attr<std::vector<double>>("dt"); }, {"'dt'", "scalar", "1-D"});
  expect_error([&] { ds.get_attr<int>("nope"); }, {"a.h5:/model/weights", "'nope'"});
}

TEST(Hdf5, GroupsNestAndListTheirMembers) {
  TempDir dir;
  {
    H5File f = H5File::create(dir / "g.h5", kSchema, 1);
    Group a = f.create_group("a");
    Group b = a.create_group("b");
    b.write("x", Eigen::VectorXd::Zero(2));
    a.write("y", std::vector<int>{1});
    expect_error([&] { f.create_group("a"); }, {"g.h5:/", "'a'", "exists"});
    expect_error([&] { a.write("y", std::vector<int>{2}); }, {"g.h5:/a", "'y'", "exists"});
    expect_error([&] { a.create_group("b/c"); }, {"g.h5:/a", "invalid name 'b/c'"});
    f.commit();
  }
  const H5File f = H5File::open(dir / "g.h5", kSchema, 1);
  EXPECT_TRUE(f.has("a"));
  EXPECT_FALSE(f.has("b"));
  EXPECT_EQ(f.list(), (std::vector<std::string>{"a"}));
  const Group a = f.group("a");
  EXPECT_EQ(a.where(), (dir / "g.h5").string() + ":/a");
  EXPECT_EQ(a.list(), (std::vector<std::string>{"b", "y"}));
  EXPECT_EQ(a.group("b").read<Eigen::VectorXd>("x"), Eigen::VectorXd::Zero(2));
  expect_error([&] { f.group("b"); }, {"g.h5:/", "no group 'b'", "[a]"});
  expect_error([&] { a.group("y"); }, {"g.h5:/a/y", "not a group"});
  expect_error([&] { a.dataset("b"); }, {"g.h5:/a/b", "not a dataset"});
}

TEST(Hdf5, ReadChecksElementTypeRankAndFixedSize) {
  TempDir dir;
  {
    H5File f = H5File::create(dir / "c.h5", kSchema, 1);
    f.write("f32", Eigen::MatrixXf::Zero(4, 2));
    f.write("vec", Eigen::VectorXd::Zero(4));
    f.write("i32", std::vector<int>{1, 2});
    f.commit();
  }
  const H5File f = H5File::open(dir / "c.h5", kSchema, 1);
  expect_error([&] { f.read<Eigen::MatrixXd>("f32"); }, {"c.h5:/f32", "float32", "expected float64"});
  expect_error([&] { f.read<std::vector<std::int64_t>>("i32"); }, {"c.h5:/i32", "int32", "expected int64"});
  expect_error([&] { f.read<std::vector<std::uint8_t>>("i32"); }, {"c.h5:/i32", "int32", "expected uint8"});
  expect_error([&] { f.read<Eigen::VectorXf>("f32"); }, {"c.h5:/f32", "rank 2", "expected rank 1"});
  expect_error([&] { f.read<Eigen::MatrixXd>("vec"); }, {"c.h5:/vec", "rank 1", "expected rank 2"});
  expect_error([&] { f.read_tensor3("f32"); }, {"c.h5:/f32", "expected rank 3"});
  expect_error([&] { f.read<RowMatrixX3f>("f32"); }, {"c.h5:/f32", "shape [4, 2]", "expected [any, 3]"});
  expect_error([&] { f.read<Eigen::Vector3d>("vec"); }, {"c.h5:/vec", "4 elements", "expected 3"});
  expect_error([&] { f.read<Eigen::VectorXd>("nothing"); }, {"c.h5:/", "no dataset 'nothing'"});
}

// Writes a valid file of about 400 kB.
void write_valid(const fs::path& path, int version = 1) {
  H5File f = H5File::create(path, kSchema, version);
  f.write("data", Eigen::MatrixXd::Random(500, 100));
  f.commit();
}

TEST(Hdf5, WrongSchemaNamesFileAndExpectedSchema) {
  TempDir dir;
  write_valid(dir / "w.h5");
  const std::string file = (dir / "w.h5").string();
  expect_error([&] { H5File::open(dir / "w.h5", "surfsup.checkpoint", 1); },
               {file, "'surfsup.checkpoint'", "'surfsup.test'"});
}

TEST(Hdf5, WrongVersionNamesFileAndBothVersions) {
  TempDir dir;
  write_valid(dir / "w.h5", 2);
  const std::string file = (dir / "w.h5").string();
  expect_error([&] { H5File::open(dir / "w.h5", kSchema, 3); }, {file, "version is 2", "version 3"});
}

TEST(Hdf5, TruncatedFileNamesFile) {
  TempDir dir;
  const fs::path path = dir / "t.h5";
  write_valid(path);
  const std::string bytes = read_file(path);
  fs::resize_file(path, bytes.size() / 2);
  expect_error([&] { H5File::open(path, kSchema, 1); }, {path.string(), "truncated", "'surfsup.test'"});
  for (std::size_t size : {std::size_t{0}, std::size_t{7}, std::size_t{100}, std::size_t{4096}, bytes.size() - 1}) {
    write_file_atomic(path, bytes.substr(0, size));
    expect_error([&] { H5File::open(path, kSchema, 1); }, {path.string()});
  }
}

TEST(Hdf5, MissingAndNonHdf5FilesNameTheFile) {
  TempDir dir;
  expect_error([&] { H5File::open(dir / "none.h5", kSchema, 1); }, {(dir / "none.h5").string(), "no such file"});
  write_file_atomic(dir / "text.h5", "this is not HDF5\n");
  expect_error([&] { H5File::open(dir / "text.h5", kSchema, 1); }, {(dir / "text.h5").string(), "not an HDF5 file"});
}

TEST(Hdf5, SchemaVersionOfWrongTypeIsRejected) {
  TempDir dir;
  {
    H5File f = H5File::create(dir / "n.h5", kSchema, 1);
    f.set_attr("schema_version", std::string("one"));
    f.commit();
  }
  expect_error([&] { H5File::open(dir / "n.h5", kSchema, 1); }, {"n.h5", "'schema_version'", "string", "integer"});
}

TEST(Hdf5, UncommittedFileLeavesNothingBehind) {
  TempDir dir;
  {
    H5File f = H5File::create(dir / "u.h5", kSchema, 1);
    f.write("x", Eigen::VectorXd::Ones(10));
    Group g = f.create_group("g");
  }
  EXPECT_FALSE(fs::exists(dir / "u.h5"));
  EXPECT_TRUE(fs::is_empty(dir.path()));
}

TEST(Hdf5, CommitReplacesAnExistingFileOnlyAtTheEnd) {
  TempDir dir;
  const fs::path path = dir / "r.h5";
  write_valid(path, 1);
  {
    H5File f = H5File::create(path, kSchema, 2);
    Group g = f.create_group("g");  // still open at commit(): closed with the file
    g.write("x", std::vector<double>{4.0});
    EXPECT_EQ(H5File::open(path, kSchema, 1).schema_version(), 1);  // the old file is untouched
    f.commit();
    expect_error([&] { f.commit(); }, {path.string(), "already committed"});
  }
  const H5File f = H5File::open(path, kSchema, 2);
  EXPECT_EQ(f.group("g").read<std::vector<double>>("x"), std::vector<double>{4.0});
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);
  H5File reader = H5File::open(path, kSchema, 2);
  expect_error([&] { reader.commit(); }, {path.string(), "opened for reading"});
}

TEST(Hdf5, MovedFileKeepsItsState) {
  TempDir dir;
  H5File a = H5File::create(dir / "m.h5", kSchema, 1);
  a.write("x", std::vector<int>{1, 2});
  H5File b = std::move(a);
  H5File c = H5File::create(dir / "other.h5", kSchema, 1);
  c = std::move(b);  // discards other.h5's temporary
  c.commit();
  EXPECT_EQ(H5File::open(dir / "m.h5", kSchema, 1).read<std::vector<int>>("x"), (std::vector<int>{1, 2}));
  EXPECT_FALSE(fs::exists(dir / "other.h5"));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);
}

}  // namespace
}  // namespace surfsup::io

namespace surfsup::io {
namespace {

// A damaged file can claim any shape (found by tests/fuzz: a trajectory asking for 2^49 bytes):
// a dataset whose shape needs more bytes than the file stores for it is refused before anything
// is allocated, with the dataset named.
TEST(Hdf5, AShapeLargerThanTheStoredDataIsRefusedBeforeAllocating) {
  const auto path = std::filesystem::temp_directory_path() / "surfsup_hdf5_huge_shape.h5";
  {
    H5File f = H5File::create(path, "surfsup.test", 1);
    f.write("small", Eigen::VectorXd::Zero(4).eval());
    f.commit();
  }
  {
    // Add, with the C API, a 2^20 x 2^20 double dataset that was never written (no storage).
    const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(file, 0);
    const hsize_t dims[2] = {hsize_t{1} << 20, hsize_t{1} << 20};
    const hid_t space = H5Screate_simple(2, dims, nullptr);
    const hid_t ds = H5Dcreate2(file, "huge", H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    ASSERT_GE(ds, 0);
    H5Dclose(ds);
    H5Sclose(space);
    H5Fclose(file);
    seal_integrity(path);  // changed in place: a new integrity header
  }
  const H5File f = H5File::open(path, "surfsup.test", 1);
  EXPECT_EQ(f.read<Eigen::VectorXd>("small").size(), 4);
  try {
    (void)f.read<Eigen::MatrixXd>("huge");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("huge"), std::string::npos) << m;
    EXPECT_NE(m.find("needs 8.8e+12 bytes, but the file stores 0 bytes for it"), std::string::npos) << m;
  }
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace surfsup::io
