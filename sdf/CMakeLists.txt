surfsup_add_module(sdf
  SOURCES sdf.cpp primitives.cpp csg.cpp transform.cpp surface_toml.cpp
  PUBLIC_DEPS surfsup::core Eigen3::Eigen Ceres::ceres tomlplusplus::tomlplusplus)
