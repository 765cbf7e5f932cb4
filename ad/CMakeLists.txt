surfsup_add_module(ad
  SOURCES
    adam.cpp
    concat.cpp
    gather.cpp
    gradcheck.cpp
    layer_norm.cpp
    linear.cpp
    mlp.cpp
    params.cpp
    relu.cpp
    row_buffer.cpp
    row_index.cpp
    scatter_add.cpp
  PUBLIC_DEPS surfsup::core Eigen3::Eigen)
