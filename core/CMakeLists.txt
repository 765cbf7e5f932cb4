configure_file(version.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/core/version.h @ONLY)
surfsup_add_module(core SOURCES error.cpp atomic_path.cpp progress.cpp statistics.cpp toml_reader.cpp PUBLIC_DEPS fmt::fmt tomlplusplus::tomlplusplus)
target_include_directories(surfsup_core PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/generated)
