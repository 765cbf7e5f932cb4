surfsup_add_module(sdf
  SOURCES
    sdf.cpp primitives.cpp csg.cpp transform.cpp surface_toml.cpp
    scalar_grid.cpp marching_cubes.cpp surface_sampling.cpp mesh_distance.cpp
    grid_sdf.cpp neural_sdf.cpp siren_fit.cpp signed_samples.cpp shape_samples.cpp deep_sdf.cpp deep_sdf_fit.cpp deep_sdf_shape.cpp mesh_chamfer.cpp winding_number.cpp render.cpp
  PUBLIC_DEPS surfsup::core surfsup::ad surfsup::io Eigen3::Eigen Ceres::ceres tomlplusplus::tomlplusplus)
# GCC 12 reports a false -Wuninitialized inside avx512fintrin.h (_mm512_undefined in Eigen's
# vectorised float sin and cos) under -march=native; only these two files use them.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(neural_sdf.cpp siren_fit.cpp deep_sdf_fit.cpp PROPERTIES COMPILE_OPTIONS -Wno-uninitialized)
endif()
