surfsup_add_module(model
  SOURCES
    features.cpp
    model.cpp
    checkpoint.cpp
    training.cpp
    metrics.cpp
    free_flight.cpp
    free_fall_window.cpp
    free_fall_response.cpp
    particle_track.cpp
    gnn.cpp
    radius_graph.cpp
    baseline_graph.cpp
    simulator.cpp
    rollout.cpp
    adjoint_rollout.cpp
  PUBLIC_DEPS surfsup::ad surfsup::sdf surfsup::io surfsup::core)
