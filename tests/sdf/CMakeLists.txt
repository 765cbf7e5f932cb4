surfsup_add_test(surfsup_sdf_tests
  SOURCES primitives_test.cpp csg_test.cpp transform_test.cpp surface_toml_test.cpp
  DEPS surfsup::sdf)
