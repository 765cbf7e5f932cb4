#pragma once
// Subcommands of the surfsup CLI. Each add_* registers its options and a callback on `app`;
// callbacks throw surfsup::Error for bad input (main prints "error: ..." and exits 1).
#include <CLI/CLI.hpp>

namespace surfsup::apps {

void add_mesh_command(CLI::App& app);
void add_simulate_command(CLI::App& app);
void add_generate_command(CLI::App& app);
void add_train_command(CLI::App& app);
void add_rollout_command(CLI::App& app);
void add_evaluate_command(CLI::App& app);
void add_probe_command(CLI::App& app);
void add_design_command(CLI::App& app);
void add_landscape_command(CLI::App& app);
void add_fit_sdf_command(CLI::App& app);
void add_contact_command(CLI::App& app);
void add_upgrade_h5_command(CLI::App& app);
void add_free_fall_command(CLI::App& app);
void add_sdf_samples_command(CLI::App& app);
void add_train_sdf_command(CLI::App& app);

}  // namespace surfsup::apps
