#pragma once
// HDF5 files: small move-only RAII handles over the C API of libhdf5 1.10 (serial build: use a
// file from one thread at a time). HDF5 headers stay in hdf5.cpp; ids are held as int64_t (hid_t).
//
// On disk:
//   * the root group carries attributes "schema" (string) and "schema_version" (int32), which
//     H5File::open checks, so a reader never misreads another kind of file;
//   * a matrix is a 2-D dataset [rows, cols] in row-major order whatever the Eigen storage order;
//     an Eigen vector (row or column) and a std::vector are 1-D; a tensor3 is 3-D, row-major;
//   * elements are float32, float64, int32, int64 or uint8, little endian;
//   * strings (datasets and attributes) are fixed-length UTF-8, any length. Reading also accepts
//     variable-length strings (as h5py writes them).
// Names are single path components (no '/'): descend with group(). Writing a dataset whose name
// exists is an Error; set_attr replaces an existing attribute. Reading checks element type and
// rank exactly (a float32 dataset is not read as double) except integer and float attributes,
// which read as any integer (range-checked) or float type.
//
// Every failure throws surfsup::Error starting with "<file>:<object path>" (the target path, not
// the temporary) and saying what was expected and what was found. HDF5's own printing of its
// error stack is switched off; its innermost message is appended to ours.
#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "core/error.h"

namespace surfsup {
class AtomicPath;
}

namespace surfsup::io {

// gzip (deflate level 4 with byte shuffle) in chunks of about 1 MiB along the first dimension.
enum class Compression { kNone, kGzip };

// A row-major float array [d0, d1, d2], e.g. a trajectory [frames, particles, 3].
struct Tensor3f {
  std::array<std::size_t, 3> dims{};
  std::vector<float> data;  // d0 * d1 * d2 values, last index fastest
};

namespace detail {

enum class ElementType { kFloat32, kFloat64, kInt32, kInt64, kUInt8 };

template <class T>
constexpr ElementType element_type_of() {
  if constexpr (std::is_same_v<T, float>) return ElementType::kFloat32;
  else if constexpr (std::is_same_v<T, double>) return ElementType::kFloat64;
  else if constexpr (std::is_same_v<T, std::int32_t>) return ElementType::kInt32;
  else if constexpr (std::is_same_v<T, std::int64_t>) return ElementType::kInt64;
  else if constexpr (std::is_same_v<T, std::uint8_t>) return ElementType::kUInt8;
  else static_assert(sizeof(T) == 0, "HDF5 datasets hold float, double, int32, int64 or uint8");
}

template <class T>
struct IsStdVector : std::false_type {};
template <class T>
struct IsStdVector<std::vector<T>> : std::true_type {};

}  // namespace detail

// Any open HDF5 object (group or dataset): its error-message prefix and its attributes.
class H5Object {
 public:
  H5Object(H5Object&& other) noexcept;
  H5Object& operator=(H5Object&& other) noexcept;
  H5Object(const H5Object&) = delete;
  H5Object& operator=(const H5Object&) = delete;
  ~H5Object();

  // "<file>:<path inside the file>", the prefix of every Error about this object.
  const std::string& where() const { return where_; }

  bool has_attr(const std::string& name) const;
  // Creates or replaces attribute `name`: float64, int32, int64, string, 1-D float64.
  void set_attr(const std::string& name, double value);
  void set_attr(const std::string& name, int value);
  void set_attr(const std::string& name, std::int64_t value);
  void set_attr(const std::string& name, const std::string& value);
  void set_attr(const std::string& name, const std::vector<double>& value);
  // T is double, int, std::int64_t, std::string or std::vector<double>. Error if the attribute
  // is missing, of another type class, of another rank (scalar vs 1-D) or out of T's range.
  template <class T>
  T get_attr(const std::string& name) const;

 protected:
  H5Object(std::int64_t id, std::string where);
  void close() noexcept;

  std::int64_t id_ = -1;
  std::string where_;
};

extern template double H5Object::get_attr<double>(const std::string&) const;
extern template int H5Object::get_attr<int>(const std::string&) const;
extern template std::int64_t H5Object::get_attr<std::int64_t>(const std::string&) const;
extern template std::string H5Object::get_attr<std::string>(const std::string&) const;
extern template std::vector<double> H5Object::get_attr<std::vector<double>>(const std::string&) const;

class Dataset : public H5Object {
 public:
  std::vector<std::size_t> shape() const;  // dims; empty for a scalar dataset

 private:
  friend class Group;
  using H5Object::H5Object;
  // Error unless the elements are `type` and the rank is `rank`; returns the shape.
  std::vector<std::size_t> checked_shape(detail::ElementType type, std::size_t rank) const;
  // Reads all elements (of `type`, already checked) into `out`.
  void read_raw(detail::ElementType type, void* out) const;
};

class Group : public H5Object {
 public:
  bool has(const std::string& name) const;      // a direct child (group or dataset) `name`
  std::vector<std::string> list() const;        // names of the direct children, sorted
  Group create_group(const std::string& name);  // Error if `name` exists
  Group group(const std::string& name) const;   // Error if missing or not a group
  Dataset dataset(const std::string& name) const;  // Error if missing or not a dataset

  // Eigen matrix or array -> 2-D [rows, cols] row-major; Eigen vector -> 1-D.
  template <class Derived>
  Dataset write(const std::string& name, const Eigen::DenseBase<Derived>& m,
                Compression compression = Compression::kNone);
  template <class T>
  Dataset write(const std::string& name, const std::vector<T>& v,
                Compression compression = Compression::kNone);
  // `data` holds dims[0] * dims[1] * dims[2] floats, row-major (null only if that is 0).
  Dataset write_tensor3(const std::string& name, const float* data, std::array<std::size_t, 3> dims,
                        Compression compression = Compression::kNone);
  Dataset write_string(const std::string& name, std::string_view text);

  // M is an Eigen matrix/array type (2-D dataset; its fixed sizes are checked) or vector type
  // (1-D dataset), or std::vector<T> (1-D). Error on missing dataset, other type, rank or size.
  template <class M>
  M read(const std::string& name) const;
  Tensor3f read_tensor3(const std::string& name) const;
  std::string read_string(const std::string& name) const;

 protected:
  friend class H5File;
  using H5Object::H5Object;

 private:
  Dataset write_raw(const std::string& name, detail::ElementType type, const void* data,
                    std::span<const std::size_t> dims, Compression compression);
};

// Whether H5File::open needs surfsup's integrity header (io/hdf5_integrity.h). A header that is
// present is always verified; kIfPresent also opens a file without one (another HDF5 writer's:
// tests, `surfsup upgrade-h5`), which libhdf5 then parses unchecked.
enum class Integrity { kRequired, kIfPresent };

// An HDF5 file. The file object is its root group (writes and attributes on it go to "/").
// Written files carry surfsup's integrity header in a 512-byte user block, filled by commit().
class H5File : public Group {
 public:
  // Creates a new file, written under a temporary name beside `path` until commit(); an
  // existing file at `path` is replaced only then. Sets the root attributes schema and
  // schema_version.
  static H5File create(const std::filesystem::path& path, const std::string& schema,
                       int schema_version);
  // Opens `path` read-only. Error (naming the file, expected vs found) if it is missing, not
  // HDF5, truncated or corrupt (its integrity header does not match), without an integrity header
  // (unless kIfPresent), or its schema or schema_version differ from the expected ones.
  static H5File open(const std::filesystem::path& path, const std::string& expected_schema,
                     int expected_version, Integrity integrity = Integrity::kRequired);

  H5File(H5File&& other) noexcept;
  H5File& operator=(H5File&& other) noexcept;
  // Closes the file; a created file that was never committed is removed.
  ~H5File();

  Group root() const;  // another handle on "/"
  const std::string& schema() const { return schema_; }
  int schema_version() const { return schema_version_; }
  const std::filesystem::path& path() const { return path_; }

  // Flushes and closes a created file and renames it into place. Handles on its groups and
  // datasets become invalid. Error if the file was opened for reading or already committed.
  void commit();

 private:
  H5File(std::int64_t file_id, std::int64_t root_id, std::filesystem::path path,
         std::unique_ptr<AtomicPath> atomic, std::string schema, int schema_version);
  void close() noexcept;

  std::int64_t file_id_ = -1;
  std::filesystem::path path_;
  std::unique_ptr<AtomicPath> atomic_;  // null when opened for reading or after commit()
  std::string schema_;
  int schema_version_ = 0;
};

// ---- templates ----------------------------------------------------------------------------

template <class Derived>
Dataset Group::write(const std::string& name, const Eigen::DenseBase<Derived>& m,
                     Compression compression) {
  using Scalar = typename Derived::Scalar;
  constexpr detail::ElementType type = detail::element_type_of<Scalar>();
  constexpr bool is_vector = Derived::IsVectorAtCompileTime;
  constexpr bool contiguous_row_major =
      std::is_base_of_v<Eigen::PlainObjectBase<Derived>, Derived> && (Derived::IsRowMajor || is_vector);
  const std::array<std::size_t, 2> dims{static_cast<std::size_t>(m.rows()), static_cast<std::size_t>(m.cols())};
  const std::array<std::size_t, 1> length{static_cast<std::size_t>(m.size())};
  const std::span<const std::size_t> shape = is_vector ? std::span<const std::size_t>(length)
                                                       : std::span<const std::size_t>(dims);
  if constexpr (contiguous_row_major) {
    return write_raw(name, type, m.derived().data(), shape, compression);
  } else {
    const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> row_major = m.derived();
    return write_raw(name, type, row_major.data(), shape, compression);
  }
}

template <class T>
Dataset Group::write(const std::string& name, const std::vector<T>& v, Compression compression) {
  const std::array<std::size_t, 1> dims{v.size()};
  return write_raw(name, detail::element_type_of<T>(), v.data(), dims, compression);
}

template <class M>
M Group::read(const std::string& name) const {
  const Dataset ds = dataset(name);
  if constexpr (detail::IsStdVector<M>::value) {
    constexpr detail::ElementType type = detail::element_type_of<typename M::value_type>();
    M out(ds.checked_shape(type, 1)[0]);
    ds.read_raw(type, out.data());
    return out;
  } else {
    using Scalar = typename M::Scalar;
    constexpr detail::ElementType type = detail::element_type_of<Scalar>();
    if constexpr (M::IsVectorAtCompileTime) {
      const auto n = static_cast<Eigen::Index>(ds.checked_shape(type, 1)[0]);
      if (M::SizeAtCompileTime != Eigen::Dynamic && n != M::SizeAtCompileTime)
        fail("{}: {} elements, expected {}", ds.where(), n, static_cast<int>(M::SizeAtCompileTime));
      M out;
      out.resize(n);
      ds.read_raw(type, out.data());
      return out;
    } else {
      const std::vector<std::size_t> shape = ds.checked_shape(type, 2);
      const auto rows = static_cast<Eigen::Index>(shape[0]);
      const auto cols = static_cast<Eigen::Index>(shape[1]);
      if ((M::RowsAtCompileTime != Eigen::Dynamic && rows != M::RowsAtCompileTime) ||
          (M::ColsAtCompileTime != Eigen::Dynamic && cols != M::ColsAtCompileTime))
        fail("{}: shape [{}, {}], expected [{}, {}]", ds.where(), rows, cols,
             M::RowsAtCompileTime == Eigen::Dynamic ? std::string("any") : std::to_string(M::RowsAtCompileTime),
             M::ColsAtCompileTime == Eigen::Dynamic ? std::string("any") : std::to_string(M::ColsAtCompileTime));
      M out;
      out.resize(rows, cols);
      if constexpr (M::IsRowMajor) {
        ds.read_raw(type, out.data());
      } else {
        Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> row_major(rows, cols);
        ds.read_raw(type, row_major.data());
        out.matrix() = row_major;
      }
      return out;
    }
  }
}

}  // namespace surfsup::io
