surfsup_add_module(model
  SOURCES
    features.cpp
    model.cpp
    gnn.cpp
    radius_graph.cpp
  PUBLIC_DEPS surfsup::ad surfsup::sdf surfsup::core)
