// surfsup — command-line entry point. Exit codes: 0 success, 1 error (bad input or failure,
// printed as "error: <what>"), 2 usage error.
#include <cstdio>

#include <fmt/format.h>

#include "apps/commands.h"
#include "core/error.h"
#include "core/version.h"

int main(int argc, char** argv) {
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
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "usage error: %s\nRun with --help for usage.\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
