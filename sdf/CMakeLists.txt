surfsup_add_module(sdf
  SOURCES
    sdf.cpp primitives.cpp csg.cpp transform.cpp surface_toml.cpp
    scalar_grid.cpp marching_cubes.cpp surface_sampling.cpp mesh_distance.cpp
    grid_sdf.cpp neural_sdf.cpp siren_fit.cpp winding_number.cpp render.cpp
  PUBLIC_DEPS surfsup::core surfsup::ad surfsup::io Eigen3::Eigen Ceres::ceres tomlplusplus::tomlplusplus)
