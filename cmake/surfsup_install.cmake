# Installation: `cmake --install <build> --prefix <dir>` installs the surfsup libraries (static),
# their headers (include/<module>/*.h, as the sources include them) and a CMake package, so that
# another project can
#   find_package(surfsup REQUIRED)
#   target_link_libraries(app PRIVATE surfsup::design)     # C API: #include "design/surfsup.h"
# The package re-finds the libraries surfsup links (cmake/surfsupConfig.cmake.in).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

if(NOT TARGET surfsup_design)
  return()
endif()

# Include directories: the source tree while building, <prefix>/include once installed.
set_property(TARGET surfsup_options PROPERTY INTERFACE_INCLUDE_DIRECTORIES
             "$<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>" "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>")
set_property(TARGET surfsup_core PROPERTY INTERFACE_INCLUDE_DIRECTORIES
             "$<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/core/generated>" "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>")

set(SURFSUP_INSTALL_TARGETS surfsup_options surfsup_core surfsup_io surfsup_ad surfsup_sdf surfsup_sph surfsup_model
    surfsup_design_core surfsup_design)
foreach(t surfsup_design_nlopt surfsup_design_ipopt surfsup_design_ceres)
  if(TARGET ${t})
    list(APPEND SURFSUP_INSTALL_TARGETS ${t})
  endif()
endforeach()
foreach(t IN LISTS SURFSUP_INSTALL_TARGETS)
  string(REPLACE "surfsup_" "" short ${t})
  set_property(TARGET ${t} PROPERTY EXPORT_NAME ${short})
endforeach()

install(TARGETS ${SURFSUP_INSTALL_TARGETS} EXPORT surfsupTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
foreach(dir core io ad sdf sph model design)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/${dir}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/${dir}
          FILES_MATCHING PATTERN "*.h")
endforeach()
install(FILES ${PROJECT_BINARY_DIR}/core/generated/core/version.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/core)

set(SURFSUP_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/surfsup)
install(EXPORT surfsupTargets NAMESPACE surfsup:: DESTINATION ${SURFSUP_CMAKE_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/surfsupConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/cmake/surfsupConfig.cmake INSTALL_DESTINATION ${SURFSUP_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/cmake/surfsupConfigVersion.cmake
                                 VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/cmake/surfsupConfig.cmake ${PROJECT_BINARY_DIR}/cmake/surfsupConfigVersion.cmake
        DESTINATION ${SURFSUP_CMAKE_DIR})
