#include "core/cluster.h"

#include <cstdio>
#include <cstdlib>
#include <limits>
#include <type_traits>

#include "core/error.h"

#ifdef SURFSUP_HAVE_MPI
// The C API only: without these, OpenMPI's and MPICH's mpi.h pull in the deprecated C++ bindings,
// which need libmpi_cxx at link time.
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif

// Every MPI call below goes through its PMPI_ name, the profiling entry point the MPI standard
// guarantees. Debian's sequential MUMPS (libdmumps_seq, pulled in by Ipopt) exports C stubs named
// MPI_Init, MPI_Comm_rank, MPI_Finalize and MPI_Wtime; where the dynamic linker meets it before
// libmpi (the ASan build's link order did), MPI_Comm_rank returned 0 on every rank and
// MPI_Finalize did nothing, so both ranks acted as rank 0 and mpirun reported an improper exit.
// Neither MUMPS library defines a PMPI_ name (nm -D --defined-only), so these always reach libmpi.
// The cost: MPI profilers that wrap the MPI_ names do not see these calls. Session also checks
// that the ranks are distinct, so any other shadowing library is caught at start.

namespace surfsup::cluster {
namespace {

int g_rank = 0, g_size = 1;

#ifdef SURFSUP_HAVE_MPI
bool launched_by_mpi() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE", "PMI_RANK"})
    if (std::getenv(v)) return true;
  return false;
}

bool g_mpi = false;  // MPI initialised by the Session

int checked_count(std::size_t n) {
  if (n > static_cast<std::size_t>(std::numeric_limits<int>::max()))
    fail("cluster: a message of {} elements exceeds MPI's int count", n);
  return static_cast<int>(n);
}
#endif

}  // namespace

Session::Session(int* argc, char*** argv) {
#ifdef SURFSUP_HAVE_MPI
  if (!launched_by_mpi()) return;
  int provided = 0;
  PMPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided);
  g_mpi = true;
  PMPI_Comm_rank(MPI_COMM_WORLD, &g_rank);
  PMPI_Comm_size(MPI_COMM_WORLD, &g_size);
  // Each rank must hold its own index (see the PMPI_ note above): gathered, they are 0 .. size - 1.
  std::vector<int> ranks(static_cast<std::size_t>(g_size), -1);
  PMPI_Allgather(&g_rank, 1, MPI_INT, ranks.data(), 1, MPI_INT, MPI_COMM_WORLD);
  for (int r = 0; r < g_size; ++r) {
    if (ranks[static_cast<std::size_t>(r)] != r) {
      std::fprintf(stderr, "error: MPI: process %d of %d reports rank %d; the MPI library is shadowed\n", r, g_size,
                   ranks[static_cast<std::size_t>(r)]);
      PMPI_Abort(MPI_COMM_WORLD, 1);
    }
  }
#else
  (void)argc;
  (void)argv;
#endif
}

Session::~Session() {
#ifdef SURFSUP_HAVE_MPI
  if (g_mpi) PMPI_Finalize();
  g_mpi = false;
#endif
  g_rank = 0;
  g_size = 1;
}

bool compiled_with_mpi() {
#ifdef SURFSUP_HAVE_MPI
  return true;
#else
  return false;
#endif
}

int rank() { return g_rank; }
int size() { return g_size; }

void barrier() {
#ifdef SURFSUP_HAVE_MPI
  if (g_mpi) PMPI_Barrier(MPI_COMM_WORLD);
#endif
}

namespace {

template <class T>
void broadcast_span(std::span<T> data, int root) {
#ifdef SURFSUP_HAVE_MPI
  if (g_mpi)
    PMPI_Bcast(data.data(), checked_count(data.size()), std::is_same_v<T, float> ? MPI_FLOAT : MPI_DOUBLE, root,
              MPI_COMM_WORLD);
#else
  (void)data;
  (void)root;
#endif
}

}  // namespace

void broadcast(std::span<float> data, int root) { broadcast_span(data, root); }
void broadcast(std::span<double> data, int root) { broadcast_span(data, root); }

std::vector<std::string> allgather(const std::string& mine) {
#ifdef SURFSUP_HAVE_MPI
  if (g_mpi) {
    const int n = checked_count(mine.size());
    std::vector<int> counts(static_cast<std::size_t>(g_size)), displs(static_cast<std::size_t>(g_size));
    PMPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, MPI_COMM_WORLD);
    std::size_t total = 0;
    for (int r = 0; r < g_size; ++r) {
      displs[static_cast<std::size_t>(r)] = checked_count(total);
      total += static_cast<std::size_t>(counts[static_cast<std::size_t>(r)]);
    }
    std::string all(total, '\0');
    PMPI_Allgatherv(mine.data(), n, MPI_CHAR, all.data(), counts.data(), displs.data(), MPI_CHAR, MPI_COMM_WORLD);
    std::vector<std::string> out;
    for (int r = 0; r < g_size; ++r)
      out.push_back(all.substr(static_cast<std::size_t>(displs[static_cast<std::size_t>(r)]),
                               static_cast<std::size_t>(counts[static_cast<std::size_t>(r)])));
    return out;
  }
#endif
  return {mine};
}

std::int64_t sum(std::int64_t value) {
#ifdef SURFSUP_HAVE_MPI
  if (g_mpi) {
    long long in = value, out = 0;
    PMPI_Allreduce(&in, &out, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
    return out;
  }
#endif
  return value;
}

bool all_equal(std::uint64_t value) {
#ifdef SURFSUP_HAVE_MPI
  if (g_mpi) {
    unsigned long long in = value, lo = 0, hi = 0;
    PMPI_Allreduce(&in, &lo, 1, MPI_UNSIGNED_LONG_LONG, MPI_MIN, MPI_COMM_WORLD);
    PMPI_Allreduce(&in, &hi, 1, MPI_UNSIGNED_LONG_LONG, MPI_MAX, MPI_COMM_WORLD);
    return lo == hi;
  }
#endif
  (void)value;
  return true;
}

void abort_all(int code) {
#ifdef SURFSUP_HAVE_MPI
  if (g_mpi) PMPI_Abort(MPI_COMM_WORLD, code);
#endif
  std::exit(code);
}

std::uint64_t fingerprint(const void* data, std::size_t bytes) {
  std::uint64_t h = 14695981039346656037ull;
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < bytes; ++i) {
    h ^= p[i];
    h *= 1099511628211ull;
  }
  return h;
}

}  // namespace surfsup::cluster
