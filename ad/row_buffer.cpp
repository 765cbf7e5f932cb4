#include "ad/row_buffer.h"

#include <sys/mman.h>

#include <cstdlib>

namespace surfsup::ad::detail {
namespace {
// At or above this size a buffer gets pages of its own.
constexpr std::size_t kMapBytes = std::size_t{1} << 20;
constexpr std::size_t kAlign = 64;
}  // namespace

void* row_buffer_allocate(std::size_t bytes) {
  if (bytes >= kMapBytes) {
    void* p = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) throw std::bad_alloc();
    // Transparent huge pages where the kernel offers them (Debian's default is "madvise"): an
    // adjoint benchmark run took 36k page faults instead of 300k and its rollout 13 % less time.
    // Advice only; failure changes nothing.
    madvise(p, bytes, MADV_HUGEPAGE);
    return p;
  }
  void* p = std::aligned_alloc(kAlign, (bytes + kAlign - 1) / kAlign * kAlign);
  if (!p) throw std::bad_alloc();
  return p;
}

void row_buffer_free(void* p, std::size_t bytes) noexcept {
  if (bytes >= kMapBytes) {
    munmap(p, bytes);
  } else {
    std::free(p);
  }
}

}  // namespace surfsup::ad::detail
