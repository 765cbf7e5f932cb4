#pragma once
// Cluster: the processes of an MPI job (issue "Beyond one machine"), and the few collectives
// surfsup needs, behind one small interface so that no other module names MPI.
//
// A process takes part in an MPI job only when an MPI launcher started it (mpirun / mpiexec /
// srun set OMPI_COMM_WORLD_SIZE, PMIX_RANK or PMI_SIZE) and the build found MPI
// (`compiled_with_mpi()`); otherwise it is the only rank (rank 0 of 1), every collective returns
// at once and every command behaves exactly as without MPI. MPI is initialised by a Session in
// main() (MPI_THREAD_FUNNELED: only the main thread calls MPI; OpenMP and worker threads inside
// a rank are unaffected) and finalised when it goes out of scope.
//
// Work division: item k of a list belongs to rank k mod size (`owns`), the same on every rank,
// so every item is computed once and the division does not depend on timing.
//
// Collectives: every rank must make the same calls in the same order (MPI's rule); sizes are
// given by the caller and must agree across ranks where stated. Errors from MPI abort the job
// (MPI's default error handler).
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace surfsup::cluster {

// RAII: initialises MPI if the process was started by an MPI launcher, finalises it at the end.
// One per process (in main). Not copyable.
class Session {
 public:
  Session(int* argc, char*** argv);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;
};

bool compiled_with_mpi();
int rank();  // 0 without MPI
int size();  // 1 without MPI
inline bool is_root() { return rank() == 0; }
inline bool owns(std::size_t k) { return static_cast<int>(k % static_cast<std::size_t>(size())) == rank(); }

void barrier();
// data (same length on every rank) <- root's data.
void broadcast(std::span<float> data, int root);
void broadcast(std::span<double> data, int root);
// Every rank's string, in rank order, on every rank (lengths may differ).
std::vector<std::string> allgather(const std::string& mine);
// Sum over the ranks (returned on every rank).
std::int64_t sum(std::int64_t value);
// True on every rank if `value` is the same on every rank.
bool all_equal(std::uint64_t value);
// Stops every rank of the job with this exit code (MPI_Abort); without MPI, std::exit.
[[noreturn]] void abort_all(int code);

// FNV-1a 64 of a byte range: a cheap fingerprint to check that ranks hold the same bits.
std::uint64_t fingerprint(const void* data, std::size_t bytes);

}  // namespace surfsup::cluster
