surfsup_add_test(surfsup_sph_tests
  SOURCES kernel_test.cpp volume_map_test.cpp sample_volume_map_test.cpp dfsph_test.cpp scene_test.cpp dataset_test.cpp contact_stats_test.cpp
  DEPS surfsup::sph)
surfsup_add_test(surfsup_sph_slow_tests SOURCES dambreak_test.cpp DEPS surfsup::sph LABELS slow)
