# The Python module's API from Python (tests/python/test_module.py), against the CLI's history.
add_test(NAME python.module
         COMMAND ${Python3_EXECUTABLE} -m unittest -v test_module
         WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(python.module PROPERTIES LABELS fast FIXTURES_REQUIRED design_tiny_model TIMEOUT 300
                     ENVIRONMENT "PYTHONPATH=$<TARGET_FILE_DIR:surfsup_python>;OMP_NUM_THREADS=1;SURFSUP_EXE=$<TARGET_FILE:surfsup>;SURFSUP_TINY_MODEL=${CMAKE_BINARY_DIR}/tests/design/tiny_model.h5;SURFSUP_PROBLEM=${PROJECT_SOURCE_DIR}/tests/design/c_example_problem.toml;SURFSUP_WORK=${CMAKE_CURRENT_BINARY_DIR}/work")

# The FreeCAD example (examples/freecad/optimize_funnel.py) against the CLI, where FreeCAD is
# installed (scripts/setup --cad). Slow: the shipped model on problems/funnel.toml twice.
find_program(FREECADCMD freecadcmd)
if(FREECADCMD)
  add_test(NAME python.freecad_example
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/freecad_test.sh ${FREECADCMD} $<TARGET_FILE:surfsup>
                   $<TARGET_FILE_DIR:surfsup_python> ${CMAKE_CURRENT_BINARY_DIR}/freecad
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(python.freecad_example PROPERTIES LABELS "slow;cad" TIMEOUT 1200)
endif()
