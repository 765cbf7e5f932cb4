#include "io/hdf5.h"

#include "io/hdf5_integrity.h"

#include <hdf5.h>

#include <algorithm>
#include <limits>
#include <system_error>
#include <utility>

#include "core/atomic_path.h"

namespace surfsup::io {
namespace fs = std::filesystem;
using detail::ElementType;

static_assert(std::is_same_v<hid_t, std::int64_t>, "hid_t is held as int64_t in io/hdf5.h");

namespace {

// Switches off HDF5's printing of its error stack (we report errors ourselves).
void silence_hdf5() {
  static thread_local const bool silenced = [] {  // the error-printing setting is per thread
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    return true;
  }();
  (void)silenced;
}

// The innermost message on HDF5's error stack (where the error was detected), then clears it.
std::string hdf5_reason() {
  std::string reason;
  H5Ewalk2(
      H5E_DEFAULT, H5E_WALK_UPWARD,
      [](unsigned n, const H5E_error2_t* e, void* out) -> herr_t {
        if (n != 0 || !e->desc) return 0;
        try {  // no exception may cross the C callback; on failure the reason stays generic
          *static_cast<std::string*>(out) = e->desc;
        } catch (...) {
        }
        return 0;
      },
      &reason);
  H5Eclear2(H5E_DEFAULT);
  return reason.empty() ? "HDF5 call failed" : reason;
}

// Throws Error "<where>: <what> (<HDF5 reason>)" if an HDF5 call returned a negative value.
template <class R>
R check(R result, const std::string& where, std::string_view what) {
  if (result < 0) fail("{}: {} ({})", where, what, hdf5_reason());
  return result;
}

// Owns an internal HDF5 id (dataspace, datatype, property list, attribute).
class Id {
 public:
  Id(hid_t id, const std::string& where, std::string_view what) : id_(check(id, where, what)) {}
  Id(const Id&) = delete;
  Id& operator=(const Id&) = delete;
  ~Id() { H5Idec_ref(id_); }
  hid_t get() const { return id_; }

 private:
  hid_t id_;
};

std::string child_where(const std::string& where, const std::string& name) {
  return where.ends_with(":/") ? where + name : where + "/" + name;
}

void check_name(const std::string& where, const std::string& name) {
  if (name.empty() || name == "." || name.find('/') != std::string::npos)
    fail("{}: invalid name '{}' (expected one path component: not empty, '.' or containing '/')", where, name);
}

hid_t file_type(ElementType t) {
  switch (t) {
    case ElementType::kFloat32: return H5T_IEEE_F32LE;
    case ElementType::kFloat64: return H5T_IEEE_F64LE;
    case ElementType::kInt32: return H5T_STD_I32LE;
    case ElementType::kInt64: return H5T_STD_I64LE;
    case ElementType::kUInt8: return H5T_STD_U8LE;
  }
  return -1;
}

hid_t memory_type(ElementType t) {
  switch (t) {
    case ElementType::kFloat32: return H5T_NATIVE_FLOAT;
    case ElementType::kFloat64: return H5T_NATIVE_DOUBLE;
    case ElementType::kInt32: return H5T_NATIVE_INT32;
    case ElementType::kInt64: return H5T_NATIVE_INT64;
    case ElementType::kUInt8: return H5T_NATIVE_UINT8;
  }
  return -1;
}

std::size_t element_size(ElementType t) {
  switch (t) {
    case ElementType::kFloat32: case ElementType::kInt32: return 4;
    case ElementType::kFloat64: case ElementType::kInt64: return 8;
    case ElementType::kUInt8: return 1;
  }
  return 0;
}

const char* to_string(ElementType t) {
  switch (t) {
    case ElementType::kFloat32: return "float32";
    case ElementType::kFloat64: return "float64";
    case ElementType::kInt32: return "int32";
    case ElementType::kInt64: return "int64";
    case ElementType::kUInt8: return "uint8";
  }
  return "?";
}

// "float32", "int16", "uint8", "string", "compound", ... for messages.
std::string describe_type(hid_t type) {
  const std::size_t bits = 8 * H5Tget_size(type);
  switch (H5Tget_class(type)) {
    case H5T_INTEGER: return fmt::format("{}int{}", H5Tget_sign(type) == H5T_SGN_NONE ? "u" : "", bits);
    case H5T_FLOAT: return fmt::format("float{}", bits);
    case H5T_STRING: return "string";
    case H5T_COMPOUND: return "compound";
    case H5T_ENUM: return "enum";
    case H5T_ARRAY: return "array";
    case H5T_VLEN: return "variable-length sequence";
    case H5T_REFERENCE: return "reference";
    case H5T_OPAQUE: return "opaque";
    case H5T_BITFIELD: return "bitfield";
    default: return "unknown type";
  }
}

bool is_element_type(hid_t type, ElementType t) {
  const H5T_class_t cls = H5Tget_class(type);
  const bool is_float = t == ElementType::kFloat32 || t == ElementType::kFloat64;
  if (cls != (is_float ? H5T_FLOAT : H5T_INTEGER) || H5Tget_size(type) != element_size(t)) return false;
  return is_float || (H5Tget_sign(type) == H5T_SGN_NONE) == (t == ElementType::kUInt8);
}

std::vector<std::size_t> space_dims(hid_t space, const std::string& where) {
  const int rank = check(H5Sget_simple_extent_ndims(space), where, "cannot read dataspace");
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  check(H5Sget_simple_extent_dims(space, dims.data(), nullptr), where, "cannot read dataspace");
  return {dims.begin(), dims.end()};
}

std::string shape_string(const std::vector<std::size_t>& dims) {
  return dims.empty() ? "scalar" : fmt::format("shape [{}]", fmt::join(dims, ", "));
}

// A fixed-length UTF-8 string type for `size` bytes (at least 1: HDF5 has no empty type).
hid_t string_type(std::size_t size, const std::string& where) {
  const hid_t t = check(H5Tcopy(H5T_C_S1), where, "cannot create string type");
  H5Tset_size(t, std::max<std::size_t>(size, 1));
  H5Tset_strpad(t, H5T_STR_NULLPAD);
  H5Tset_cset(t, H5T_CSET_UTF8);
  return t;
}

// Reads a scalar string from a dataset or attribute `obj` with stored type `type`; `read`
// is H5Dread- or H5Aread-like: read(obj, memory_type, buffer).
template <class Read>
std::string read_string_value(hid_t obj, hid_t type, hid_t space, const std::string& where, Read read) {
  if (H5Tget_class(type) != H5T_STRING) fail("{}: element type is {}, expected string", where, describe_type(type));
  if (H5Sget_simple_extent_ndims(space) != 0)
    fail("{}: {}, expected a scalar string", where, shape_string(space_dims(space, where)));
  if (H5Tis_variable_str(type) > 0) {
    const Id mem(H5Tcopy(H5T_C_S1), where, "cannot create string type");
    H5Tset_size(mem.get(), H5T_VARIABLE);
    H5Tset_cset(mem.get(), H5Tget_cset(type));
    char* text = nullptr;
    check(read(obj, mem.get(), &text), where, "cannot read string");
    std::string out = text ? text : "";
    H5free_memory(text);
    return out;
  }
  const std::size_t size = H5Tget_size(type);
  const Id mem(string_type(size, where), where, "cannot create string type");
  H5Tset_cset(mem.get(), H5Tget_cset(type));
  std::string out(size, '\0');
  check(read(obj, mem.get(), out.data()), where, "cannot read string");
  out.resize(std::min(out.find('\0'), size));
  return out;
}

}  // namespace

// ---- H5Object -----------------------------------------------------------------------------

H5Object::H5Object(std::int64_t id, std::string where) : id_(id), where_(std::move(where)) {}

H5Object::H5Object(H5Object&& other) noexcept
    : id_(std::exchange(other.id_, -1)), where_(std::move(other.where_)) {}

H5Object& H5Object::operator=(H5Object&& other) noexcept {
  if (this != &other) {
    close();
    id_ = std::exchange(other.id_, -1);
    where_ = std::move(other.where_);
  }
  return *this;
}

H5Object::~H5Object() { close(); }

void H5Object::close() noexcept {
  // A handle may outlive its file's commit() (which closes every object of the file): skip ids
  // HDF5 no longer knows.
  if (id_ >= 0 && H5Iis_valid(id_) > 0) H5Idec_ref(id_);
  id_ = -1;
}

bool H5Object::has_attr(const std::string& name) const {
  return check(H5Aexists(id_, name.c_str()), where_, fmt::format("cannot look up attribute '{}'", name)) > 0;
}

namespace {

// Replaces attribute `name` of `obj` by one of file type `ftype`, memory type `mtype`, `space`.
void put_attr(hid_t obj, const std::string& where, const std::string& name, hid_t ftype, hid_t mtype,
              hid_t space, const void* data) {
  const std::string what = fmt::format("cannot write attribute '{}'", name);
  if (check(H5Aexists(obj, name.c_str()), where, what) > 0) check(H5Adelete(obj, name.c_str()), where, what);
  const Id attr(H5Acreate2(obj, name.c_str(), ftype, space, H5P_DEFAULT, H5P_DEFAULT), where, what);
  if (H5Sget_simple_extent_npoints(space) > 0) check(H5Awrite(attr.get(), mtype, data), where, what);
}

void put_scalar_attr(hid_t obj, const std::string& where, const std::string& name, hid_t ftype, hid_t mtype,
                     const void* data) {
  const Id space(H5Screate(H5S_SCALAR), where, "cannot create dataspace");
  put_attr(obj, where, name, ftype, mtype, space.get(), data);
}

}  // namespace

void H5Object::set_attr(const std::string& name, double value) {
  put_scalar_attr(id_, where_, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &value);
}

void H5Object::set_attr(const std::string& name, int value) {
  put_scalar_attr(id_, where_, name, H5T_STD_I32LE, H5T_NATIVE_INT, &value);
}

void H5Object::set_attr(const std::string& name, std::int64_t value) {
  put_scalar_attr(id_, where_, name, H5T_STD_I64LE, H5T_NATIVE_INT64, &value);
}

void H5Object::set_attr(const std::string& name, const std::string& value) {
  const Id type(string_type(value.size(), where_), where_, "cannot create string type");
  const std::string padded = value.empty() ? std::string(1, '\0') : value;
  put_scalar_attr(id_, where_, name, type.get(), type.get(), padded.data());
}

void H5Object::set_attr(const std::string& name, const std::vector<double>& value) {
  const hsize_t n = value.size();
  const Id space(H5Screate_simple(1, &n, nullptr), where_, "cannot create dataspace");
  put_attr(id_, where_, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, space.get(), value.data());
}

template <class T>
T H5Object::get_attr(const std::string& name) const {
  const std::string where = fmt::format("{}: attribute '{}'", where_, name);
  if (!has_attr(name)) fail("{}: attribute '{}' is missing", where_, name);
  const Id attr(H5Aopen(id_, name.c_str(), H5P_DEFAULT), where, "cannot open");
  const Id type(H5Aget_type(attr.get()), where, "cannot read type");
  const Id space(H5Aget_space(attr.get()), where, "cannot read dataspace");
  const std::vector<std::size_t> dims = space_dims(space.get(), where);
  const H5T_class_t cls = H5Tget_class(type.get());

  if constexpr (std::is_same_v<T, std::string>) {
    return read_string_value(attr.get(), type.get(), space.get(), where, H5Aread);
  } else if constexpr (std::is_same_v<T, std::vector<double>>) {
    if (cls != H5T_FLOAT) fail("{}: type is {}, expected float64 array", where, describe_type(type.get()));
    if (dims.size() != 1) fail("{}: {}, expected 1-D", where, shape_string(dims));
    std::vector<double> out(dims[0]);
    if (!out.empty()) check(H5Aread(attr.get(), H5T_NATIVE_DOUBLE, out.data()), where, "cannot read");
    return out;
  } else {
    constexpr bool is_float = std::is_floating_point_v<T>;
    if (cls != (is_float ? H5T_FLOAT : H5T_INTEGER))
      fail("{}: type is {}, expected {}", where, describe_type(type.get()), is_float ? "float64" : "an integer");
    if (!dims.empty()) fail("{}: {}, expected a scalar", where, shape_string(dims));
    if constexpr (is_float) {
      double value = 0;
      check(H5Aread(attr.get(), H5T_NATIVE_DOUBLE, &value), where, "cannot read");
      return value;
    } else {
      // Read in a type that holds every stored value, then range-check into T.
      const bool is_u64 = H5Tget_sign(type.get()) == H5T_SGN_NONE && H5Tget_size(type.get()) >= 8;
      std::int64_t value = 0;
      if (is_u64) {
        std::uint64_t u = 0;
        check(H5Aread(attr.get(), H5T_NATIVE_UINT64, &u), where, "cannot read");
        if (u > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()))
          fail("{}: value {} is out of range for int64", where, u);
        value = static_cast<std::int64_t>(u);
      } else {
        check(H5Aread(attr.get(), H5T_NATIVE_INT64, &value), where, "cannot read");
      }
      if constexpr (std::is_same_v<T, int>) {
        if (value < std::numeric_limits<int>::min() || value > std::numeric_limits<int>::max())
          fail("{}: value {} is out of range for int32", where, value);
      }
      return static_cast<T>(value);
    }
  }
}

template double H5Object::get_attr<double>(const std::string&) const;
template int H5Object::get_attr<int>(const std::string&) const;
template std::int64_t H5Object::get_attr<std::int64_t>(const std::string&) const;
template std::string H5Object::get_attr<std::string>(const std::string&) const;
template std::vector<double> H5Object::get_attr<std::vector<double>>(const std::string&) const;

// ---- Dataset ----------------------------------------------------------------------------

std::vector<std::size_t> Dataset::shape() const {
  const Id space(H5Dget_space(id_), where_, "cannot read dataspace");
  return space_dims(space.get(), where_);
}

std::vector<std::size_t> Dataset::checked_shape(ElementType type, std::size_t rank) const {
  const Id stored(H5Dget_type(id_), where_, "cannot read element type");
  if (!is_element_type(stored.get(), type))
    fail("{}: element type is {}, expected {}", where_, describe_type(stored.get()), to_string(type));
  std::vector<std::size_t> dims = shape();
  if (dims.size() != rank) fail("{}: {} (rank {}), expected rank {}", where_, shape_string(dims), dims.size(), rank);
  // A damaged file can claim any shape: before anything is allocated for it, the shape must fit in
  // what the file stores for the dataset (gzip, the only filter surfsup writes, expands at most
  // about 1032x; unfiltered data is stored as is).
  double logical = static_cast<double>(element_size(type));
  for (std::size_t d : dims) logical *= static_cast<double>(d);
  if (logical > 0) {
    const double stored = static_cast<double>(H5Dget_storage_size(id_));
    const Id plist(H5Dget_create_plist(id_), where_, "cannot read the creation properties");
    const bool filtered = H5Pget_nfilters(plist.get()) > 0;
    if (logical > (filtered ? 1100.0 * stored : stored))
      fail("{}: {} needs {:.3g} bytes, but the file stores {:.3g} bytes for it (a damaged or truncated file)", where_,
           shape_string(dims), logical, stored);
  }
  return dims;
}

void Dataset::read_raw(ElementType type, void* out) const {
  const Id space(H5Dget_space(id_), where_, "cannot read dataspace");
  if (H5Sget_simple_extent_npoints(space.get()) == 0) return;
  check(H5Dread(id_, memory_type(type), H5S_ALL, H5S_ALL, H5P_DEFAULT, out), where_, "cannot read data");
}

// ---- Group ------------------------------------------------------------------------------

bool Group::has(const std::string& name) const {
  check_name(where_, name);
  return check(H5Lexists(id_, name.c_str(), H5P_DEFAULT), where_, fmt::format("cannot look up '{}'", name)) > 0;
}

std::vector<std::string> Group::list() const {
  std::vector<std::string> names;
  hsize_t index = 0;
  check(H5Literate(
            id_, H5_INDEX_NAME, H5_ITER_INC, &index,
            [](hid_t, const char* name, const H5L_info_t*, void* out) -> herr_t {
              try {
                static_cast<std::vector<std::string>*>(out)->emplace_back(name);
                return 0;
              } catch (...) {
                return -1;
              }
            },
            &names),
        where_, "cannot list members");
  return names;
}

Group Group::create_group(const std::string& name) {
  if (has(name)) fail("{}: cannot create group '{}': the name exists", where_, name);
  const std::string where = child_where(where_, name);
  return Group(check(H5Gcreate2(id_, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), where,
                     "cannot create group"),
               where);
}

Group Group::group(const std::string& name) const {
  if (!has(name)) fail("{}: no group '{}' (members: [{}])", where_, name, fmt::join(list(), ", "));
  const std::string where = child_where(where_, name);
  return Group(check(H5Gopen2(id_, name.c_str(), H5P_DEFAULT), where, "exists but is not a group"), where);
}

Dataset Group::dataset(const std::string& name) const {
  if (!has(name)) fail("{}: no dataset '{}' (members: [{}])", where_, name, fmt::join(list(), ", "));
  const std::string where = child_where(where_, name);
  return Dataset(check(H5Dopen2(id_, name.c_str(), H5P_DEFAULT), where, "exists but is not a dataset"), where);
}

Dataset Group::write_raw(const std::string& name, ElementType type, const void* data,
                         std::span<const std::size_t> dims, Compression compression) {
  if (has(name)) fail("{}: cannot write dataset '{}': the name exists", where_, name);
  const std::string where = child_where(where_, name);
  const std::vector<hsize_t> h_dims(dims.begin(), dims.end());
  hsize_t count = 1;
  for (hsize_t d : h_dims) count *= d;
  const Id space(H5Screate_simple(static_cast<int>(h_dims.size()), h_dims.data(), nullptr), where,
                 "cannot create dataspace");
  const Id props(H5Pcreate(H5P_DATASET_CREATE), where, "cannot create property list");
  if (compression == Compression::kGzip && count > 0) {
    // Whole rows of the first dimension, about 1 MiB per chunk.
    std::vector<hsize_t> chunk = h_dims;
    const hsize_t row = count / h_dims[0] * element_size(type);
    chunk[0] = std::clamp<hsize_t>((hsize_t{1} << 20) / row, 1, h_dims[0]);
    check(H5Pset_chunk(props.get(), static_cast<int>(chunk.size()), chunk.data()), where, "cannot set chunks");
    check(H5Pset_shuffle(props.get()), where, "cannot set shuffle filter");
    check(H5Pset_deflate(props.get(), 4), where, "cannot set gzip filter");
  }
  Dataset ds(check(H5Dcreate2(id_, name.c_str(), file_type(type), space.get(), H5P_DEFAULT, props.get(),
                              H5P_DEFAULT),
                   where, "cannot create dataset"),
             where);
  if (count > 0) check(H5Dwrite(ds.id_, memory_type(type), H5S_ALL, H5S_ALL, H5P_DEFAULT, data), where, "cannot write data");
  return ds;
}

Dataset Group::write_tensor3(const std::string& name, const float* data, std::array<std::size_t, 3> dims,
                             Compression compression) {
  return write_raw(name, ElementType::kFloat32, data, dims, compression);
}

Tensor3f Group::read_tensor3(const std::string& name) const {
  const Dataset ds = dataset(name);
  const std::vector<std::size_t> shape = ds.checked_shape(ElementType::kFloat32, 3);
  Tensor3f out{{shape[0], shape[1], shape[2]}, std::vector<float>(shape[0] * shape[1] * shape[2])};
  ds.read_raw(ElementType::kFloat32, out.data.data());
  return out;
}

Dataset Group::write_string(const std::string& name, std::string_view text) {
  if (has(name)) fail("{}: cannot write dataset '{}': the name exists", where_, name);
  const std::string where = child_where(where_, name);
  const Id type(string_type(text.size(), where), where, "cannot create string type");
  const Id space(H5Screate(H5S_SCALAR), where, "cannot create dataspace");
  Dataset ds(check(H5Dcreate2(id_, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                   where, "cannot create dataset"),
             where);
  const std::string padded = text.empty() ? std::string(1, '\0') : std::string(text);
  check(H5Dwrite(ds.id_, type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, padded.data()), where, "cannot write data");
  return ds;
}

std::string Group::read_string(const std::string& name) const {
  const Dataset ds = dataset(name);
  const Id type(H5Dget_type(ds.id_), ds.where(), "cannot read element type");
  const Id space(H5Dget_space(ds.id_), ds.where(), "cannot read dataspace");
  return read_string_value(ds.id_, type.get(), space.get(), ds.where(), [](hid_t obj, hid_t mem, void* buf) {
    return H5Dread(obj, mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf);
  });
}

// ---- H5File -----------------------------------------------------------------------------

namespace {

// File access: closing the file closes every object still open in it, so commit() really
// closes (and flushes) the file before it is renamed.
hid_t file_access(const std::string& where) {
  const hid_t fapl = check(H5Pcreate(H5P_FILE_ACCESS), where, "cannot create property list");
  H5Pset_fclose_degree(fapl, H5F_CLOSE_STRONG);
  return fapl;
}

}  // namespace

H5File::H5File(std::int64_t file_id, std::int64_t root_id, fs::path path, std::unique_ptr<AtomicPath> atomic,
               std::string schema, int schema_version)
    : Group(root_id, path.string() + ":/"),
      file_id_(file_id),
      path_(std::move(path)),
      atomic_(std::move(atomic)),
      schema_(std::move(schema)),
      schema_version_(schema_version) {}

H5File::H5File(H5File&& other) noexcept
    : Group(std::move(other)),
      file_id_(std::exchange(other.file_id_, -1)),
      path_(std::move(other.path_)),
      atomic_(std::move(other.atomic_)),
      schema_(std::move(other.schema_)),
      schema_version_(other.schema_version_) {}

H5File& H5File::operator=(H5File&& other) noexcept {
  if (this != &other) {
    close();
    Group::operator=(std::move(other));
    file_id_ = std::exchange(other.file_id_, -1);
    path_ = std::move(other.path_);
    atomic_ = std::move(other.atomic_);
    schema_ = std::move(other.schema_);
    schema_version_ = other.schema_version_;
  }
  return *this;
}

H5File::~H5File() { close(); }

void H5File::close() noexcept {
  H5Object::close();
  if (file_id_ >= 0) H5Fclose(file_id_);
  file_id_ = -1;
  atomic_.reset();  // removes an uncommitted temporary
}

H5File H5File::create(const fs::path& path, const std::string& schema, int schema_version) {
  silence_hdf5();
  const std::string where = path.string();
  auto atomic = std::make_unique<AtomicPath>(path);
  const Id fapl(file_access(where), where, "cannot create property list");
  // The user block that commit() fills with the integrity header (io/hdf5_integrity.h).
  const Id fcpl(check(H5Pcreate(H5P_FILE_CREATE), where, "cannot create property list"), where,
                "cannot create property list");
  check(H5Pset_userblock(fcpl.get(), kUserBlockBytes), where, "cannot reserve the user block");
  const hid_t file = check(H5Fcreate(atomic->temp().c_str(), H5F_ACC_TRUNC, fcpl.get(), fapl.get()), where,
                           fmt::format("cannot create HDF5 file (temporary {})", atomic->temp().string()));
  const hid_t root = H5Gopen2(file, "/", H5P_DEFAULT);
  if (root < 0) {
    H5Fclose(file);
    check(root, where, "cannot open root group");
  }
  H5File f(file, root, path, std::move(atomic), schema, schema_version);
  f.set_attr("schema", schema);
  f.set_attr("schema_version", schema_version);
  return f;
}

H5File H5File::open(const fs::path& path, const std::string& expected_schema, int expected_version,
                    Integrity integrity) {
  silence_hdf5();
  const std::string where = path.string();
  const std::string expected = fmt::format("expected an HDF5 file with schema '{}' version {}", expected_schema,
                                           expected_version);
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) fail("{}: no such file ({})", where, expected);
  // Before libhdf5 parses a byte (io/hdf5_integrity.h).
  IntegrityStatus status;
  try {
    status = verify_integrity(path);
  } catch (const Error& e) {
    fail("{} ({})", e.what(), expected);
  }
  if (status == IntegrityStatus::kAbsent && integrity == Integrity::kRequired) {
    // libhdf5 is not asked (not even H5Fis_hdf5): the file is untrusted.
    if (!starts_with_hdf5_signature(path)) fail("{}: not an HDF5 file written by surfsup ({})", where, expected);
    fail("{}: no surfsup integrity header (written by another HDF5 program or by an older surfsup); if you trust "
         "the file, add one with `surfsup upgrade-h5 {}` ({})",
         where, where, expected);
  }
  const Id fapl(file_access(where), where, "cannot create property list");
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl.get());
  if (file < 0) {
    const std::string reason = hdf5_reason();
    if (H5Fis_hdf5(path.c_str()) == 0) fail("{}: not an HDF5 file (no HDF5 signature; {})", where, expected);
    fail("{}: cannot open HDF5 file, truncated or corrupt ({}; {})", where, reason, expected);
  }
  const hid_t root = H5Gopen2(file, "/", H5P_DEFAULT);
  if (root < 0) {
    H5Fclose(file);
    fail("{}: cannot open root group, corrupt file ({}; {})", where, hdf5_reason(), expected);
  }
  H5File f(file, root, path, nullptr, "", 0);
  if (!f.has_attr("schema")) fail("{}: no 'schema' attribute ({})", where, expected);
  f.schema_ = f.get_attr<std::string>("schema");
  if (f.schema_ != expected_schema) fail("{}: schema is '{}', {}", where, f.schema_, expected);
  if (!f.has_attr("schema_version")) fail("{}: no 'schema_version' attribute ({})", where, expected);
  f.schema_version_ = f.get_attr<int>("schema_version");
  if (f.schema_version_ != expected_version)
    fail("{}: schema '{}' version is {}, {}", where, f.schema_, f.schema_version_, expected);
  return f;
}

Group H5File::root() const {
  return Group(check(H5Gopen2(file_id_, "/", H5P_DEFAULT), where_, "cannot open root group"), where_);
}

void H5File::commit() {
  if (!atomic_) fail("{}: cannot commit: the file was opened for reading or is already committed", path_.string());
  H5Object::close();
  const herr_t closed = H5Fclose(file_id_);
  file_id_ = -1;
  check(closed, path_.string(), "cannot flush and close file");
  seal_integrity(atomic_->temp());
  atomic_->commit();
  atomic_.reset();
}

}  // namespace surfsup::io
