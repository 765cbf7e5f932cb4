#pragma once
// Limits before work (issue "Reliability pass"): a job whose estimated memory exceeds what the
// machine has is refused when its input is read, with the estimate, instead of failing (or being
// killed) an hour in.
#include <string>

namespace surfsup {

// Physical memory of this machine in bytes (sysconf); SURFSUP_MEMORY_BYTES overrides it (tests,
// or a share of a shared node).
double physical_memory_bytes();

// Throws Error "<what> needs about X GiB of memory (<detail>); this machine has Y GiB" if `bytes`
// exceeds physical_memory_bytes() (or is not finite).
void check_fits_in_memory(double bytes, const std::string& what, const std::string& detail);

}  // namespace surfsup
