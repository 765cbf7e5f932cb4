surfsup_add_module(sph
  SOURCES neighbor_search.cpp boundary_map.cpp grid_spline.cpp volume_map.cpp sample_volume_map.cpp dfsph.cpp scene.cpp trajectory.cpp simulate.cpp dataset.cpp contact_stats.cpp
  PUBLIC_DEPS surfsup::sdf surfsup::io surfsup::core
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
