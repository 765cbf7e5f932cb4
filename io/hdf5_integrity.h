#pragma once
// surfsup's integrity header for HDF5 files (issue "Reliability pass"; results/reliability.md).
//
// Every file io::H5File writes starts with a 512-byte HDF5 user block, a region libhdf5 leaves to
// its user and skips (the superblock follows at offset 512). surfsup fills it on commit with
//   bytes 0-15   magic "surfsup-h5-crc32"
//   bytes 16-19  header version (uint32, little endian; 1)
//   bytes 20-23  CRC-32 (zlib's) of every byte after the block (uint32, little endian)
//   bytes 24-31  the number of those bytes (uint64, little endian)
//   the rest     zero
// and H5File::open verifies it before libhdf5 parses anything. Why: libhdf5 1.10.8 (Debian 12)
// reads damaged metadata with use-after-frees, leaks and allocations of up to 2^63 bytes
// (found by tests/fuzz); with the check, a truncated, extended or altered file is refused by
// this code, naming the file, and only bytes surfsup wrote reach libhdf5.
//
// A file without the header (written by another HDF5 program or by surfsup before the header)
// is refused by H5File::open unless the caller asks for Integrity::kIfPresent; add_integrity_header
// (`surfsup upgrade-h5 FILE`) gives it one, once its owner trusts it.
#include <cstddef>
#include <cstdint>
#include <filesystem>

namespace surfsup::io {

inline constexpr std::size_t kUserBlockBytes = 512;

enum class IntegrityStatus {
  kValid,   // the header is there and the length and CRC-32 match
  kAbsent,  // no header: the file does not start with the magic (or is shorter than the block)
};

// Checks `path`'s header. Throws Error naming the file if the file cannot be read, or if it has a
// header and its length or CRC-32 differ from what was written (truncated, extended or changed
// since), or the header's version is unknown. Reads the whole file once.
IntegrityStatus verify_integrity(const std::filesystem::path& path);

// Whether `path` starts with the 8-byte HDF5 signature (an HDF5 file without a user block); false
// if it cannot be read. Reads 8 bytes, parses nothing.
bool starts_with_hdf5_signature(const std::filesystem::path& path);

// Writes the header for the current contents of `path`, a file whose first 512 bytes are a user
// block (as H5File::create makes it), over whatever the block holds. For H5File::commit and for
// tools and tests that change a file in place. Throws Error if the file is shorter than the block.
void seal_integrity(const std::filesystem::path& path);

// Gives a file without a header one: the file is rewritten (atomically) as the 512-byte block
// followed by its old bytes; HDF5 finds the superblock at offset 512 and takes it as its base
// address. Throws Error if the file already has a header, or does not start with the HDF5
// signature (it is not HDF5, or has a user block of its own). The contents are not parsed: the
// caller vouches for them.
void add_integrity_header(const std::filesystem::path& path);

}  // namespace surfsup::io
