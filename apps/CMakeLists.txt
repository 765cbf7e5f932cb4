add_executable(surfsup main.cpp mesh_command.cpp simulate_command.cpp generate_command.cpp
  train_command.cpp training_data.cpp learned_rollout.cpp rollout_command.cpp evaluate_command.cpp probe_command.cpp
  design_command.cpp fit_sdf_command.cpp interrupt.cpp landscape_command.cpp contact_command.cpp
  upgrade_h5_command.cpp training_recipe.cpp free_fall_command.cpp
  sdf_family_recipe.cpp sdf_samples_command.cpp train_sdf_command.cpp)
target_link_libraries(surfsup PRIVATE surfsup_options surfsup::design surfsup::model surfsup::sph surfsup::sdf surfsup::io CLI11::CLI11 nlohmann_json::nlohmann_json)
# The executable sits at build/surfsup.
set_target_properties(surfsup PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
