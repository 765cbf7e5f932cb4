#include "io/hdf5_integrity.h"

#include <zlib.h>

#include <array>
#include <cstring>
#include <fstream>
#include <string_view>
#include <vector>

#include "core/atomic_path.h"
#include "core/error.h"

namespace surfsup::io {
namespace fs = std::filesystem;
namespace {

constexpr std::string_view kMagic = "surfsup-h5-crc32";  // 16 bytes
constexpr std::uint32_t kHeaderVersion = 1;
constexpr std::string_view kHdf5Signature = "\x89HDF\r\n\x1a\n";
constexpr std::size_t kChunk = std::size_t{1} << 20;
static_assert(kMagic.size() == 16);

struct Header {
  std::uint32_t version = 0;
  std::uint32_t crc = 0;
  std::uint64_t length = 0;
};

void put_le(unsigned char* p, std::uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) p[i] = static_cast<unsigned char>(v >> (8 * i));
}
std::uint64_t get_le(const unsigned char* p, int bytes) {
  std::uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v |= static_cast<std::uint64_t>(p[i]) << (8 * i);
  return v;
}

std::array<unsigned char, kUserBlockBytes> encode(const Header& h) {
  std::array<unsigned char, kUserBlockBytes> b{};
  std::memcpy(b.data(), kMagic.data(), kMagic.size());
  put_le(b.data() + 16, h.version, 4);
  put_le(b.data() + 20, h.crc, 4);
  put_le(b.data() + 24, h.length, 8);
  return b;
}

// CRC-32 and length of the bytes of `in` from its current position to the end.
Header checksum_rest(std::istream& in, const fs::path& path) {
  Header h;
  h.version = kHeaderVersion;
  uLong crc = crc32_z(0L, Z_NULL, 0);
  std::vector<char> buf(kChunk);
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    const auto got = static_cast<std::size_t>(in.gcount());
    crc = crc32_z(crc, reinterpret_cast<const Bytef*>(buf.data()), got);
    h.length += got;
  }
  if (in.bad()) fail("{}: read error while checking the file", path.string());
  h.crc = static_cast<std::uint32_t>(crc);
  return h;
}

std::ifstream open_in(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail("{}: cannot open for reading", path.string());
  return in;
}

// The first kUserBlockBytes of the file (fewer if it is shorter); `got` is how many were read.
std::array<unsigned char, kUserBlockBytes> read_block(std::ifstream& in, std::size_t& got) {
  std::array<unsigned char, kUserBlockBytes> b{};
  in.read(reinterpret_cast<char*>(b.data()), static_cast<std::streamsize>(b.size()));
  got = static_cast<std::size_t>(in.gcount());
  return b;
}

bool has_magic(const std::array<unsigned char, kUserBlockBytes>& b, std::size_t got) {
  return got == kUserBlockBytes && std::memcmp(b.data(), kMagic.data(), kMagic.size()) == 0;
}

}  // namespace

IntegrityStatus verify_integrity(const fs::path& path) {
  std::ifstream in = open_in(path);
  std::size_t got = 0;
  const auto block = read_block(in, got);
  if (!has_magic(block, got)) return IntegrityStatus::kAbsent;
  const Header stored{static_cast<std::uint32_t>(get_le(block.data() + 16, 4)),
                      static_cast<std::uint32_t>(get_le(block.data() + 20, 4)), get_le(block.data() + 24, 8)};
  if (stored.version != kHeaderVersion)
    fail("{}: integrity header version {} is not one this surfsup reads ({})", path.string(), stored.version,
         kHeaderVersion);
  const Header now = checksum_rest(in, path);
  if (now.length != stored.length)
    fail("{}: corrupt file: {} bytes after the header, {} were written (truncated or extended since)", path.string(),
         now.length, stored.length);
  if (now.crc != stored.crc)
    fail("{}: corrupt file: its CRC-32 is {:08x}, {:08x} was written (changed or damaged since)", path.string(), now.crc,
         stored.crc);
  return IntegrityStatus::kValid;
}

bool starts_with_hdf5_signature(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  char b[8] = {};
  in.read(b, sizeof b);
  return in.gcount() == 8 && std::memcmp(b, kHdf5Signature.data(), kHdf5Signature.size()) == 0;
}

void seal_integrity(const fs::path& path) {
  Header h;
  {
    std::ifstream in = open_in(path);
    std::size_t got = 0;
    (void)read_block(in, got);
    if (got < kUserBlockBytes)
      fail("{}: {} bytes, shorter than the {}-byte user block the header goes in", path.string(), got, kUserBlockBytes);
    h = checksum_rest(in, path);
  }
  std::fstream out(path, std::ios::binary | std::ios::in | std::ios::out);
  if (!out) fail("{}: cannot open for writing the integrity header", path.string());
  const auto b = encode(h);
  out.seekp(0);
  out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
  out.flush();
  if (!out) fail("{}: cannot write the integrity header", path.string());
}

void add_integrity_header(const fs::path& path) {
  std::string bytes;
  {
    std::ifstream in = open_in(path);
    std::size_t got = 0;
    const auto block = read_block(in, got);
    if (has_magic(block, got)) fail("{}: already has an integrity header", path.string());
    if (!starts_with_hdf5_signature(path))
      fail("{}: does not start with the HDF5 signature (not an HDF5 file, or one with a user block of its own)",
           path.string());
    in.clear();
    in.seekg(0);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    if (in.bad()) fail("{}: read error", path.string());
  }
  Header h;
  h.version = kHeaderVersion;
  h.crc = static_cast<std::uint32_t>(
      crc32_z(crc32_z(0L, Z_NULL, 0), reinterpret_cast<const Bytef*>(bytes.data()), bytes.size()));
  h.length = bytes.size();
  const auto b = encode(h);
  write_file_atomic(path, std::string(reinterpret_cast<const char*>(b.data()), b.size()) + bytes);
}

}  // namespace surfsup::io
