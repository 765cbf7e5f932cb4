surfsup_add_test(surfsup_design_tests
  SOURCES problem_test.cpp objectives_test.cpp optimizers_test.cpp run_test.cpp
  DEPS surfsup::design surfsup::ad nlohmann_json::nlohmann_json)
