surfsup_add_module(model
  SOURCES
    features.cpp
    gnn.cpp
    radius_graph.cpp
  PUBLIC_DEPS surfsup::ad surfsup::sdf surfsup::core)
