surfsup_add_test(surfsup_ad_tests
  SOURCES
    adam_test.cpp
    concat_test.cpp
    gather_scatter_test.cpp
    gradcheck_test.cpp
    layer_norm_test.cpp
    linear_test.cpp
    mlp_test.cpp
    params_test.cpp
    relu_test.cpp
    row_buffer_test.cpp
  DEPS surfsup::ad)
