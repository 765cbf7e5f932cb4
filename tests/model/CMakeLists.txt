surfsup_add_test(surfsup_model_tests
  SOURCES
    features_test.cpp
    gnn_test.cpp
    radius_graph_test.cpp
    baseline_graph_test.cpp
    training_test.cpp
    metrics_test.cpp
    free_flight_test.cpp
    free_fall_window_test.cpp
    free_fall_response_test.cpp
    particle_track_test.cpp
    inward_loss_test.cpp
    sdf_features_test.cpp
  DEPS surfsup::model)

surfsup_add_test(surfsup_model_slow_tests
  SOURCES gnn_paper_test.cpp
  DEPS surfsup::model
  LABELS slow)

surfsup_add_test(surfsup_rollout_tests
  SOURCES
    adjoint_rollout_test.cpp
    rollout_test.cpp
    simulator_test.cpp
  DEPS surfsup::model)
