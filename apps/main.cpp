// surfsup — command-line entry point. Exit codes: 0 success, 1 error (bad input or failure,
// printed as "error: <what>"), 2 usage error.
//
// Under an MPI launcher (core/cluster.h) every rank runs the same command on its share of the
// work. An error on any rank stops the whole job, printed once: rank 0 prints at once and aborts
// the job; another rank waits 3 seconds first, so that an error every rank meets (bad input is
// read by all of them) is printed by rank 0 alone, which aborts the job during that wait (1 s was
// too short under load: cli.mpi_two_ranks saw rank 1's copy of the message in a loaded CI run). A
// refused command line is printed by rank 0 only.
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>

#include <fmt/format.h>

#include "apps/commands.h"
#include "core/cluster.h"
#include "core/error.h"
#include "core/version.h"

namespace {

// every_rank: the error is one that every rank meets alike (the command line itself), so only
// rank 0 prints it; the others wait to be stopped by its abort (and abort themselves after 30 s).
int report_error(const char* kind, const char* what, int code, const char* hint = nullptr, bool every_rank = false) {
  if (surfsup::cluster::size() > 1) {
    if (!surfsup::cluster::is_root()) {
      std::this_thread::sleep_for(std::chrono::seconds(every_rank ? 30 : 3));
      if (every_rank) surfsup::cluster::abort_all(code);
    }
    std::fprintf(stderr, "%s: %s (rank %d of %d)\n", kind, what, surfsup::cluster::rank(), surfsup::cluster::size());
    if (hint) std::fprintf(stderr, "%s", hint);
    std::fflush(stderr);
    surfsup::cluster::abort_all(code);
  }
  std::fprintf(stderr, "%s: %s\n", kind, what);
  if (hint) std::fprintf(stderr, "%s", hint);
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  const surfsup::cluster::Session cluster_session(&argc, &argv);
  CLI::App app{"surfsup: learned fluid simulation around SDF surfaces, and design of those surfaces"};
  app.set_version_flag("--version", std::string("surfsup ") + surfsup::kVersion);
  app.require_subcommand(1);
  surfsup::apps::add_mesh_command(app);
  surfsup::apps::add_fit_sdf_command(app);
  surfsup::apps::add_simulate_command(app);
  surfsup::apps::add_generate_command(app);
  surfsup::apps::add_train_command(app);
  surfsup::apps::add_rollout_command(app);
  surfsup::apps::add_evaluate_command(app);
  surfsup::apps::add_probe_command(app);
  surfsup::apps::add_design_command(app);
  surfsup::apps::add_landscape_command(app);
  surfsup::apps::add_contact_command(app);
  surfsup::apps::add_upgrade_h5_command(app);
  surfsup::apps::add_free_fall_command(app);
  surfsup::apps::add_sdf_samples_command(app);
  surfsup::apps::add_train_sdf_command(app);
  // Under MPI only the commands that divide their work over the ranks run; the others would run
  // once per rank and write the same files.
  if (surfsup::cluster::size() > 1 && argc > 1 && argv[1][0] != '-') {
    const std::string cmd = argv[1];
    if (cmd != "design" && cmd != "landscape" && cmd != "generate" && cmd != "train")
      return report_error("error",
                          ("'" + cmd + "' does not divide its work over MPI ranks (design with a [sweep], landscape, "
                           "generate and train do); run it without mpirun").c_str(),
                          1, nullptr, true);
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    return report_error("usage error", e.what(), 2, "Run with --help for usage.\n");
  } catch (const std::exception& e) {
    return report_error("error", e.what(), 1);
  }
  return 0;
}
