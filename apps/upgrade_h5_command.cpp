// surfsup upgrade-h5 FILE...: gives HDF5 files without surfsup's integrity header one
// (io/hdf5_integrity.h), so that `H5File::open` accepts them: files written by surfsup before the
// header, or by another HDF5 program (h5py). The contents are not parsed, only vouched for by the
// user who runs it; a file that already has a valid header is left as it is, and one whose header
// does not match its contents is an error (it was damaged after it was written).
#include <fmt/format.h>

#include "apps/commands.h"
#include "core/error.h"
#include "io/hdf5_integrity.h"

namespace surfsup::apps {

void add_upgrade_h5_command(CLI::App& app) {
  auto files = std::make_shared<std::vector<std::string>>();
  CLI::App* cmd = app.add_subcommand(
      "upgrade-h5", "Add surfsup's integrity header to HDF5 files written without one (older surfsup, other programs)");
  cmd->add_option("files", *files, "HDF5 files to upgrade in place")->required()->check(CLI::ExistingFile);
  cmd->callback([files] {
    int added = 0;
    for (const std::string& f : *files) {
      if (io::verify_integrity(f) == io::IntegrityStatus::kValid) {
        fmt::print("{}: already has an integrity header\n", f);
        continue;
      }
      io::add_integrity_header(f);
      fmt::print("{}: integrity header added\n", f);
      ++added;
    }
    fmt::print("{} of {} files upgraded\n", added, files->size());
  });
}

}  // namespace surfsup::apps
