#include "core/resources.h"

#include <unistd.h>

#include <cmath>
#include <cstdlib>

#include "core/error.h"

namespace surfsup {

double physical_memory_bytes() {
  if (const char* v = std::getenv("SURFSUP_MEMORY_BYTES")) {
    char* end = nullptr;
    const double b = std::strtod(v, &end);
    if (end != v && b > 0) return b;
  }
  const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGE_SIZE);
  return pages > 0 && page > 0 ? static_cast<double>(pages) * static_cast<double>(page) : 1e18;
}

void check_fits_in_memory(double bytes, const std::string& what, const std::string& detail) {
  const double have = physical_memory_bytes();
  if (std::isfinite(bytes) && bytes <= have) return;
  constexpr double kGiB = 1024.0 * 1024.0 * 1024.0;
  fail("{} needs about {:.3g} GiB of memory ({}); this machine has {:.1f} GiB", what, bytes / kGiB, detail, have / kGiB);
}

}  // namespace surfsup
