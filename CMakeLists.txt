cmake_minimum_required(VERSION 3.25)
# C is enabled because FindHDF5 needs it (see ../shared/DEPENDENCIES.md).
project(surfsup VERSION 0.1.0 DESCRIPTION "Learning fluid simulation for novel surfaces, and designing them"
        LANGUAGES C CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SURFSUP_NATIVE "Compile with -march=native (turn off for portable binaries)" ON)
option(SURFSUP_BUILD_TESTS "Build the unit tests" ON)
option(SURFSUP_BUILD_BENCH "Build the benchmarks" ON)
option(SURFSUP_MPI "Use MPI where it is found (core/cluster.h: sweeps, landscapes, generate, training)" ON)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Ceres 2.1 REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(tomlplusplus 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(PkgConfig REQUIRED)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)
if(SURFSUP_MPI)
  find_package(MPI COMPONENTS C)  # OpenMPI from Debian (libopenmpi-dev); optional
endif()

include(cmake/surfsup.cmake)

if(SURFSUP_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  include(GoogleTest)
endif()

# Modules bottom-up (DESIGN.md): core <- io, ad <- sdf <- sph, model <- design <- apps.
# core/ is the shared base (Error, atomic files, progress) that DESIGN.md's bottom modules both need.
set(SURFSUP_MODULES core io ad sdf sph model design)
foreach(m IN LISTS SURFSUP_MODULES)
  if(EXISTS ${PROJECT_SOURCE_DIR}/${m}/CMakeLists.txt)
    add_subdirectory(${m})
  endif()
endforeach()
add_subdirectory(apps)
if(SURFSUP_BUILD_TESTS)
  foreach(m IN LISTS SURFSUP_MODULES)
    if(EXISTS ${PROJECT_SOURCE_DIR}/tests/${m}/CMakeLists.txt)
      add_subdirectory(tests/${m})
    endif()
  endforeach()
  add_subdirectory(tests/apps)
endif()
if(SURFSUP_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
# Install rules and the CMake package (find_package(surfsup) -> surfsup::design).
include(cmake/surfsup_install.cmake)
