add_library(surfsup_bench_support STATIC markdown_reporter.cpp)
target_link_libraries(surfsup_bench_support PUBLIC surfsup_options benchmark::benchmark fmt::fmt)

add_executable(sdf_bench sdf_bench.cpp)
target_link_libraries(sdf_bench PRIVATE surfsup_options surfsup_bench_support surfsup::sdf)

add_executable(gnn_bench gnn_bench.cpp)
target_link_libraries(gnn_bench PRIVATE surfsup_options surfsup_bench_support surfsup::model)

add_executable(sph_bench sph_bench.cpp)
target_link_libraries(sph_bench PRIVATE surfsup_options surfsup_bench_support surfsup::sph)

add_executable(adjoint_bench adjoint_bench.cpp)
target_link_libraries(adjoint_bench PRIVATE surfsup_options surfsup_bench_support surfsup::model)

add_executable(volume_map_bench volume_map_bench.cpp)
target_link_libraries(volume_map_bench PRIVATE surfsup_options surfsup_bench_support surfsup::sph)

add_executable(neural_sdf_bench neural_sdf_bench.cpp)
target_link_libraries(neural_sdf_bench PRIVATE surfsup_options surfsup_bench_support surfsup::sdf)

add_executable(winding_number_bench winding_number_bench.cpp)
target_link_libraries(winding_number_bench PRIVATE surfsup_options surfsup_bench_support surfsup::sdf)
