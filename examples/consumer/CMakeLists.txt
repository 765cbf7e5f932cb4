# A separate project using an installed surfsup: find_package(surfsup) and surfsup::design (the C
# API). Build: cmake -S examples/consumer -B build-consumer -DCMAKE_PREFIX_PATH=<install prefix>
cmake_minimum_required(VERSION 3.25)
project(surfsup_consumer LANGUAGES C CXX)
find_package(surfsup 0.1 REQUIRED)
add_executable(consumer ../design_c/design_example.c)
target_link_libraries(consumer PRIVATE surfsup::design)
# The libraries are C++: link with the C++ driver.
set_target_properties(consumer PROPERTIES LINKER_LANGUAGE CXX)
