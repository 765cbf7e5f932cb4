# Build options shared by every surfsup target (never global flags): warnings, optimisation, OpenMP.
add_library(surfsup_options INTERFACE)
target_compile_options(surfsup_options INTERFACE
  $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic>
  $<$<AND:$<COMPILE_LANGUAGE:CXX>,$<CONFIG:Release>>:-O3>
  # GCC 12 reports false -Wmaybe-uninitialized inside avx512fintrin.h for Eigen's vectorised
  # reductions (colwise sums, norms) under -march=native; the warning points into system headers.
  $<$<AND:$<COMPILE_LANGUAGE:CXX>,$<CXX_COMPILER_ID:GNU>>:-Wno-maybe-uninitialized>)
if(SURFSUP_NATIVE)
  target_compile_options(surfsup_options INTERFACE $<$<COMPILE_LANGUAGE:CXX>:-march=native>)
endif()
target_include_directories(surfsup_options INTERFACE ${PROJECT_SOURCE_DIR})
# Sanitizers (issue "Reliability pass"): every surfsup target, and what links them, built with
# ASan and UBSan; a UBSan report aborts (no recovery), so a test that triggers one fails. The
# fuzz build adds libFuzzer's coverage instrumentation (the targets themselves link -fsanitize=fuzzer).
if(SURFSUP_SANITIZE OR SURFSUP_FUZZ)
  set(surfsup_sanitizers -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  target_compile_options(surfsup_options INTERFACE ${surfsup_sanitizers} -g)
  target_link_options(surfsup_options INTERFACE ${surfsup_sanitizers})
endif()
if(SURFSUP_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "SURFSUP_FUZZ needs clang (libFuzzer): configure with CC=clang CXX=clang++ (scripts/fuzz does)")
  endif()
  target_compile_options(surfsup_options INTERFACE -fsanitize=fuzzer-no-link)
endif()
target_link_libraries(surfsup_options INTERFACE OpenMP::OpenMP_CXX)

# surfsup_add_module(<name> SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# Creates library surfsup_<name> with alias surfsup::<name>.
function(surfsup_add_module name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(surfsup_${name} ${ARG_SOURCES})
  add_library(surfsup::${name} ALIAS surfsup_${name})
  target_link_libraries(surfsup_${name} PUBLIC surfsup_options ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
endfunction()

# surfsup_add_test(<name> SOURCES ... DEPS ... [LABELS ...])
# One GoogleTest executable; each TEST becomes a ctest test carrying LABELS (e.g. "slow").
function(surfsup_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE surfsup_options ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  if(NOT ARG_LABELS)
    set(ARG_LABELS fast)
  endif()
  # One OpenMP thread per test process: ctest runs tests in parallel, and oversubscribed OpenMP
  # barriers spin (tens of times slower). Tests of thread-count behaviour set threads themselves.
  gtest_discover_tests(${name} PROPERTIES LABELS "${ARG_LABELS}" ENVIRONMENT "OMP_NUM_THREADS=1"
                       WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} DISCOVERY_TIMEOUT 60)
endfunction()
