surfsup_add_test(surfsup_design_tests
  SOURCES problem_test.cpp objectives_test.cpp optimizers_test.cpp difference_gradient_test.cpp run_test.cpp landscape_test.cpp c_api_test.cpp code_neighbours_test.cpp
  DEPS surfsup::design surfsup::ad nlohmann_json::nlohmann_json)

# Programs: the tiny model for the tests below, and the C example (examples/design_c).
add_executable(design_write_tiny_model write_tiny_model.cpp)
target_link_libraries(design_write_tiny_model PRIVATE surfsup_options surfsup::model)
add_executable(design_c_example ${PROJECT_SOURCE_DIR}/examples/design_c/design_example.c)
target_link_libraries(design_c_example PRIVATE surfsup::design)
set_target_properties(design_c_example PROPERTIES LINKER_LANGUAGE CXX)
add_executable(design_c_api_robustness c_api_robustness.c)
target_link_libraries(design_c_api_robustness PRIVATE surfsup::design)
set_target_properties(design_c_api_robustness PROPERTIES LINKER_LANGUAGE CXX)

set(tiny_model ${CMAKE_CURRENT_BINARY_DIR}/tiny_model.h5)
add_test(NAME design.tiny_model COMMAND design_write_tiny_model ${tiny_model})
set_tests_properties(design.tiny_model PROPERTIES FIXTURES_SETUP design_tiny_model LABELS fast)
add_test(NAME design.c_example
         COMMAND design_c_example ${tiny_model} ${CMAKE_CURRENT_SOURCE_DIR}/c_example_problem.toml
                 ${CMAKE_CURRENT_BINARY_DIR}/c_example_out 2)
set_tests_properties(design.c_example PROPERTIES FIXTURES_REQUIRED design_tiny_model LABELS fast
                     ENVIRONMENT "OMP_NUM_THREADS=1" WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                     PASS_REGULAR_EXPRESSION "wrote .*final_from_c.stl")
# cmake --install, then a separate project with find_package(surfsup) built and run.
add_test(NAME design.install_find_package
         COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                 -DWORK=${CMAKE_CURRENT_BINARY_DIR}/install_test -DMODEL=${tiny_model}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/install_test.cmake)
set_tests_properties(design.install_find_package PROPERTIES FIXTURES_REQUIRED design_tiny_model LABELS slow
                     ENVIRONMENT "OMP_NUM_THREADS=1" TIMEOUT 600)
# Ctrl-C (SIGINT) through the CLI, then --resume.
add_test(NAME design.cli_interrupt_resume
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/interrupt_test.sh $<TARGET_FILE:surfsup> ${tiny_model}
                 ${CMAKE_CURRENT_SOURCE_DIR}/c_example_problem.toml ${CMAKE_CURRENT_BINARY_DIR}/interrupt_test)
set_tests_properties(design.cli_interrupt_resume PROPERTIES FIXTURES_REQUIRED design_tiny_model LABELS slow
                     ENVIRONMENT "OMP_NUM_THREADS=1" TIMEOUT 300)
# surfsup landscape through the CLI (files, resume, a bad --grid).
add_test(NAME design.landscape_cli
         COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:surfsup> -DMODEL=${tiny_model}
                 -DPROBLEM=${CMAKE_CURRENT_SOURCE_DIR}/c_example_problem.toml -DWORK=${CMAKE_CURRENT_BINARY_DIR}/landscape_cli
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/landscape_cli.cmake)
set_tests_properties(design.landscape_cli PROPERTIES FIXTURES_REQUIRED design_tiny_model LABELS fast
                     ENVIRONMENT "OMP_NUM_THREADS=1")
# The C API cannot be crashed: null, foreign and freed handles, null outputs, a stopping callback (in C).
add_test(NAME design.c_api_robustness
         COMMAND design_c_api_robustness ${tiny_model} ${CMAKE_CURRENT_SOURCE_DIR}/c_example_problem.toml
                 ${CMAKE_CURRENT_BINARY_DIR}/c_api_robustness)
set_tests_properties(design.c_api_robustness PROPERTIES FIXTURES_REQUIRED design_tiny_model LABELS fast
                     ENVIRONMENT "OMP_NUM_THREADS=1" PASS_REGULAR_EXPRESSION "every call returned a status")
