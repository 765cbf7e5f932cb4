# Installs the build tree into a fresh prefix, then configures, builds and runs a separate project
# (examples/consumer) that uses find_package(surfsup) and links surfsup::design.
#   cmake -DBUILD_DIR=... -DSOURCE_DIR=... -DWORK=... -DMODEL=... -P install_test.cmake
file(REMOVE_RECURSE ${WORK})
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${WORK}/prefix
                RESULT_VARIABLE rc OUTPUT_QUIET)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "cmake --install failed (${rc})")
endif()
foreach(f include/design/surfsup.h include/core/version.h lib/cmake/surfsup/surfsupConfig.cmake
          lib/cmake/surfsup/surfsupTargets.cmake lib/libsurfsup_design.a)
  if(NOT EXISTS ${WORK}/prefix/${f})
    message(FATAL_ERROR "not installed: ${f}")
  endif()
endforeach()
execute_process(COMMAND ${CMAKE_COMMAND} -S ${SOURCE_DIR}/examples/consumer -B ${WORK}/build
                        -DCMAKE_PREFIX_PATH=${WORK}/prefix -DCMAKE_BUILD_TYPE=Release
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "configuring the consumer project failed (${rc})")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build ${WORK}/build RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "building the consumer project failed (${rc})")
endif()
execute_process(COMMAND ${WORK}/build/consumer ${MODEL} ${SOURCE_DIR}/tests/design/c_example_problem.toml ${WORK}/out 2
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "the consumer program failed (${rc})")
endif()
if(NOT EXISTS ${WORK}/out/final_from_c.stl)
  message(FATAL_ERROR "the consumer program wrote no mesh")
endif()
