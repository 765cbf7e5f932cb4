# libFuzzer targets (issue "Reliability pass"), built with -DSURFSUP_FUZZ=ON under clang with ASan
# and UBSan (scripts/fuzz configures build-fuzz/ and runs them). One target per reader of outside
# input; seeds in tests/fuzz/corpus/<target>/.
foreach(t surface_toml scene_toml dataset_recipe problem_toml grid_spec mesh checkpoint trajectory history grid_sdf
          neural_sdf training_recipe)
  add_executable(fuzz_${t} fuzz_${t}.cpp)
  target_link_libraries(fuzz_${t} PRIVATE surfsup_options surfsup::design)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
endforeach()
# The training recipe's reader lives in the CLI (apps/), which is no library: compiled in.
target_sources(fuzz_training_recipe PRIVATE ${PROJECT_SOURCE_DIR}/apps/training_recipe.cpp)
target_link_libraries(fuzz_training_recipe PRIVATE surfsup::model)
# Targets that need less than the whole library stack link only what they read with.
foreach(t furniture_library sdf_family_recipe deep_sdf_family shape_samples)
  add_executable(fuzz_${t} fuzz_${t}.cpp)
  target_link_libraries(fuzz_${t} PRIVATE surfsup_options surfsup::io)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
endforeach()
target_link_libraries(fuzz_furniture_library PRIVATE PkgConfig::LIBZIP)  # tests/io/zip_fixture.h packs text inputs
# The family recipe's reader lives in the CLI (apps/), which is no library: compiled in.
target_sources(fuzz_sdf_family_recipe PRIVATE ${PROJECT_SOURCE_DIR}/apps/sdf_family_recipe.cpp)
target_link_libraries(fuzz_sdf_family_recipe PRIVATE surfsup::sdf)
target_link_libraries(fuzz_deep_sdf_family PRIVATE surfsup::sdf)
target_link_libraries(fuzz_shape_samples PRIVATE surfsup::sdf)
