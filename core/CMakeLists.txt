configure_file(version.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/core/version.h @ONLY)
surfsup_add_module(core SOURCES error.cpp atomic_path.cpp cluster.cpp resources.cpp progress.cpp statistics.cpp toml_reader.cpp PUBLIC_DEPS fmt::fmt tomlplusplus::tomlplusplus)
target_include_directories(surfsup_core PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/generated)
# MPI is private to cluster.cpp; a static library still passes MPI::MPI_C on to whoever links core.
if(MPI_C_FOUND)
  target_compile_definitions(surfsup_core PRIVATE SURFSUP_HAVE_MPI)
  target_link_libraries(surfsup_core PRIVATE MPI::MPI_C)
endif()
