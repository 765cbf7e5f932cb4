#include "core/atomic_path.h"

#include <unistd.h>

#include <atomic>
#include <fstream>
#include <sstream>
#include <system_error>

#include "core/error.h"

namespace surfsup {
namespace fs = std::filesystem;

AtomicPath::AtomicPath(fs::path target) : target_(std::move(target)) {
  static std::atomic<int> counter{0};
  fs::path dir = target_.parent_path();
  if (!dir.empty()) {
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) fail("{}: cannot create folder: {}", dir.string(), ec.message());
  }
  temp_ = dir / fmt::format(".{}.tmp-{}-{}", target_.filename().string(), ::getpid(), counter++);
}

AtomicPath::~AtomicPath() {
  if (!committed_) {
    std::error_code ec;
    fs::remove(temp_, ec);
  }
}

void AtomicPath::commit() {
  std::error_code ec;
  if (!fs::exists(temp_, ec)) fail("{}: nothing was written (temporary {} missing)", target_.string(), temp_.string());
  fs::rename(temp_, target_, ec);
  if (ec) fail("{}: cannot rename temporary into place: {}", target_.string(), ec.message());
  committed_ = true;
}

void write_file_atomic(const fs::path& target, const std::string& bytes) {
  AtomicPath out(target);
  {
    std::ofstream f(out.temp(), std::ios::binary);
    if (!f) fail("{}: cannot open for writing", out.temp().string());
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    f.flush();
    if (!f) fail("{}: write failed", out.temp().string());
  }
  out.commit();
}

std::string read_file(const fs::path& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) fail("{}: cannot open file", path.string());
  std::ostringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

}  // namespace surfsup
