# HDF5 stays private: io/hdf5.h holds HDF5 ids as int64_t and includes no HDF5 header.
surfsup_add_module(io
  SOURCES hdf5.cpp hdf5_integrity.cpp mesh_io.cpp mesh_stats.cpp zip_archive.cpp properties.cpp furniture_catalog.cpp vtk.cpp png.cpp draw.cpp plot.cpp heat_map.cpp
  PUBLIC_DEPS surfsup::core Eigen3::Eigen
  PRIVATE_DEPS hdf5::hdf5 PkgConfig::STB ZLIB::ZLIB PkgConfig::LIBZIP)
