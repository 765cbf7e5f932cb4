surfsup_add_test(surfsup_io_tests
  SOURCES mesh_stats_test.cpp draw_test.cpp plot_test.cpp heat_map_test.cpp hdf5_test.cpp hdf5_foreign_test.cpp hdf5_integrity_test.cpp mesh_io_test.cpp vtk_test.cpp png_test.cpp
          zip_archive_test.cpp properties_test.cpp furniture_catalog_test.cpp
  DEPS surfsup::io hdf5::hdf5 PkgConfig::LIBZIP)
