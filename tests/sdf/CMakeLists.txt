surfsup_add_test(surfsup_sdf_tests
  SOURCES primitives_test.cpp csg_test.cpp transform_test.cpp surface_toml_test.cpp
          marching_cubes_test.cpp surface_sampling_test.cpp mesh_distance_test.cpp grid_sdf_test.cpp neural_sdf_test.cpp siren_fit_test.cpp winding_number_test.cpp sdf_vjp_test.cpp shape_samples_test.cpp deep_sdf_test.cpp deep_sdf_shape_test.cpp
  DEPS surfsup::sdf surfsup::ad)
