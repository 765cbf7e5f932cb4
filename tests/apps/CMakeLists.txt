# End-to-end checks of the surfsup executable: output, files and exit codes.
set(cli_out ${CMAKE_CURRENT_BINARY_DIR}/out)
add_test(NAME cli.mesh_funnel
         COMMAND surfsup mesh problems/surfaces/funnel.toml -o ${cli_out}/funnel.ply --resolution 48 --size 96 72
                 --png ${cli_out}/funnel.png
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(cli.mesh_funnel PROPERTIES LABELS fast
                     PASS_REGULAR_EXPRESSION "closed and oriented.*wrote .*funnel.ply.*wrote .*funnel.png")
add_test(NAME cli.error_exit_code
         COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:surfsup> -DOUT=${cli_out} -P ${CMAKE_CURRENT_SOURCE_DIR}/cli_errors.cmake
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(cli.error_exit_code PROPERTIES LABELS fast)
add_test(NAME cli.simulate_small_scene
         COMMAND surfsup simulate tests/apps/small_scene.toml -o ${cli_out}/small.h5 --vtk ${cli_out}/vtk --png ${cli_out}/png
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(cli.simulate_small_scene PROPERTIES LABELS fast ENVIRONMENT "OMP_NUM_THREADS=1"
                     PASS_REGULAR_EXPRESSION "small.h5: 11 frames, .* status ok")
