surfsup_add_test(surfsup_core_tests SOURCES atomic_path_test.cpp cluster_test.cpp resources_test.cpp statistics_test.cpp toml_reader_test.cpp DEPS surfsup::core)
