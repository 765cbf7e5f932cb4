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
set_tests_properties(cli.simulate_small_scene PROPERTIES FIXTURES_SETUP small_trajectory)
add_test(NAME cli.contact_small_scene
         COMMAND surfsup contact ${cli_out}/small.h5 --settled 0.02 --csv ${cli_out}/small_contact.csv
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(cli.contact_small_scene PROPERTIES LABELS fast FIXTURES_REQUIRED small_trajectory
                     PASS_REGULAR_EXPRESSION "floor: lowest particle centre after 0.02 s +0\\.[0-9]+ m.*surface: smallest F.*water above")

# The learned-simulator pipeline end to end on the tiny dataset, in a scratch folder (relative
# paths of the recipes resolve there): generate -> train -> rollout -> evaluate.
set(pipeline ${cli_out}/pipeline)
file(MAKE_DIRECTORY ${pipeline})
add_test(NAME cli.tiny_clean COMMAND ${CMAKE_COMMAND} -E rm -rf data build ev rollout.h5 fast_block.h5 WORKING_DIRECTORY ${pipeline})
add_test(NAME cli.tiny_generate COMMAND surfsup generate --workers 2 ${PROJECT_SOURCE_DIR}/problems/datasets/tiny.toml
         WORKING_DIRECTORY ${pipeline})
add_test(NAME cli.tiny_train COMMAND surfsup train ${PROJECT_SOURCE_DIR}/problems/training/tiny.toml
         WORKING_DIRECTORY ${pipeline})
add_test(NAME cli.tiny_rollout
         COMMAND surfsup rollout --model build/tmp/tiny-model.h5 --data data/tiny/test/00000.h5 -o rollout.h5
         WORKING_DIRECTORY ${pipeline})
add_test(NAME cli.tiny_evaluate
         COMMAND surfsup evaluate --models build/tmp/tiny-model.h5 --sets data/tiny:test --projection -o ev/table1
         WORKING_DIRECTORY ${pipeline})
set_tests_properties(cli.tiny_clean PROPERTIES LABELS fast FIXTURES_SETUP tiny_clean)
set_tests_properties(cli.tiny_generate PROPERTIES LABELS fast FIXTURES_REQUIRED tiny_clean FIXTURES_SETUP tiny_data
                     PASS_REGULAR_EXPRESSION "6 scenes generated, 0 already there, 0 failed")
set_tests_properties(cli.tiny_train PROPERTIES LABELS fast FIXTURES_REQUIRED tiny_data FIXTURES_SETUP tiny_model
                     ENVIRONMENT "OMP_NUM_THREADS=1"
                     PASS_REGULAR_EXPRESSION "tiny-model.h5: 300 steps in .* validation loss .*curves build/tmp/tiny-model.png")
set_tests_properties(cli.tiny_rollout PROPERTIES LABELS fast FIXTURES_REQUIRED "tiny_data;tiny_model"
                     ENVIRONMENT "OMP_NUM_THREADS=1"
                     PASS_REGULAR_EXPRESSION "rollout.h5: [0-9]+ steps, status .*vs ground truth over [0-9]+ frames: mean Chamfer")
set_tests_properties(cli.tiny_evaluate PROPERTIES LABELS fast FIXTURES_REQUIRED "tiny_data;tiny_model"
                     ENVIRONMENT "OMP_NUM_THREADS=1"
                     PASS_REGULAR_EXPRESSION "Chamfer surface per frame it counts \\(cm.*\\| tiny \\(test\\) \\| 1 \\| [0-9.]+ \\| [0-9.]+ \\|.*Mean Chamfer by horizon \\(cm per frame; frames 1-50 / 51-100 / 101-200 / 201-end\\).*\\| tiny \\(test\\) \\| 1 \\| [0-9.]+ / [-0-9.]+ / [-0-9.]+ / [-0-9.]+ \\|.*Chamfer surface per frame it counts, by horizon.*Chamfer surface on the scenes every column ran to the end.*Scenes that every column ran to the trajectory's end: tiny [01] of 1\\..*Diverged rollouts.*tiny \\(test\\) \\| 1 \\| [01] / 1 \\| [01] / 1 \\|.*written: ev/table1.md, ev/table1.json")
# The weights' moving average (ema_decay) is written beside the checkpoint as a model file of its own.
add_test(NAME cli.train_writes_the_weight_average
         COMMAND bash -c "sed -e 's#^checkpoint = .*#checkpoint = \"build/tmp/ema-model.h5\"#' -e 's#^seed = 3#seed = 3\\nema_decay = 0.99#' ${PROJECT_SOURCE_DIR}/problems/training/tiny.toml > ema.toml && rm -f build/tmp/ema-model.h5 build/tmp/ema-model.ema.h5 && $<TARGET_FILE:surfsup> train ema.toml --steps 20 && $<TARGET_FILE:surfsup> rollout --model build/tmp/ema-model.ema.h5 --data data/tiny/test/00000.h5 --steps 3 -o ema_rollout.h5"
         WORKING_DIRECTORY ${pipeline})
set_tests_properties(cli.train_writes_the_weight_average PROPERTIES LABELS fast FIXTURES_REQUIRED tiny_data
                     ENVIRONMENT "OMP_NUM_THREADS=1"
                     PASS_REGULAR_EXPRESSION "ema-model.h5: 20 steps in .*ema_rollout.h5: 3 steps, status ok")
# Limits before work: a training set that does not fit the (claimed) memory is refused before it
# is loaded, with the estimate.
add_test(NAME cli.train_refused_over_memory
         COMMAND bash -c "sed 's#^checkpoint = .*#checkpoint = \"build/tmp/never.h5\"#' ${PROJECT_SOURCE_DIR}/problems/training/tiny.toml > over_memory.toml && SURFSUP_MEMORY_BYTES=10000 $<TARGET_FILE:surfsup> train over_memory.toml; test $? -eq 1 && test ! -e build/tmp/never.h5 && echo refused-before-work"
         WORKING_DIRECTORY ${pipeline})
set_tests_properties(cli.train_refused_over_memory PROPERTIES LABELS fast FIXTURES_REQUIRED tiny_data
                     PASS_REGULAR_EXPRESSION "error: training on data/tiny needs about [0-9.e+-]+ GiB of memory \\(its train and valid trajectories held as float positions, 12 B per particle and frame\\); this machine has")
add_test(NAME cli.rollout_prints_the_failed_particle
         COMMAND surfsup rollout --model build/tmp/tiny-model.h5 --scene ${CMAKE_CURRENT_SOURCE_DIR}/fast_block_scene.toml
                 -o fast_block.h5
         WORKING_DIRECTORY ${pipeline})
set_tests_properties(cli.rollout_prints_the_failed_particle PROPERTIES LABELS fast FIXTURES_REQUIRED tiny_model
                     ENVIRONMENT "OMP_NUM_THREADS=1"
                     PASS_REGULAR_EXPRESSION "status left_container at step [0-9]+ \\(particle [0-9]+, .*\nparticle [0-9]+ before it failed \\(frame: position m \\| velocity m/s \\| acceleration in g \\| neighbours within R = 0.11 m; frames before 0 are the history a scene's velocities imply\\):\n +-5: \\( *0\\.[0-9]+, .*\\| \\( +-, +-, +-\\) \\|")
# A model trained in one box runs in a larger room only when asked (--scene-container).
add_test(NAME cli.rollout_refuses_another_container
         COMMAND surfsup rollout --model build/tmp/tiny-model.h5 --scene ${CMAKE_CURRENT_SOURCE_DIR}/big_room_scene.toml -o big_room.h5
         WORKING_DIRECTORY ${pipeline})
set_tests_properties(cli.rollout_refuses_another_container PROPERTIES LABELS fast FIXTURES_REQUIRED tiny_model
                     PASS_REGULAR_EXPRESSION "error: .*big_room_scene.toml: container \\[-1, -0.5, 0\\] - \\[2, 1.5, 1.5\\], but the model.s wall features assume")
add_test(NAME cli.rollout_in_the_scene_container
         COMMAND surfsup rollout --model build/tmp/tiny-model.h5 --scene ${CMAKE_CURRENT_SOURCE_DIR}/big_room_scene.toml
                 --scene-container -o big_room.h5
         WORKING_DIRECTORY ${pipeline})
set_tests_properties(cli.rollout_in_the_scene_container PROPERTIES LABELS fast FIXTURES_REQUIRED tiny_model
                     ENVIRONMENT "OMP_NUM_THREADS=1"
                     PASS_REGULAR_EXPRESSION "big_room.h5: 10 steps, status ok")
# The surface-particle study: one column per count for a GNS baseline, and the study's picture.
add_test(NAME cli.evaluate_surface_particles
         COMMAND bash -c "sed -e 's#^checkpoint = .*#checkpoint = \"build/tmp/tiny-gns.h5\"#' -e 's#^kind = .*#kind = \"gns_baseline\"#' ${PROJECT_SOURCE_DIR}/problems/training/tiny.toml > tiny_gns.toml && rm -f build/tmp/tiny-gns.h5 ev/sp.surface_particles.png && $<TARGET_FILE:surfsup> train tiny_gns.toml --steps 5 > /dev/null && $<TARGET_FILE:surfsup> evaluate --models build/tmp/tiny-model.h5,build/tmp/tiny-gns.h5 --sets data/tiny:test --steps 8 --surface-particles 40,fluid -o ev/sp && test -s ev/sp.surface_particles.png"
         WORKING_DIRECTORY ${pipeline})
set_tests_properties(cli.evaluate_surface_particles PROPERTIES LABELS fast FIXTURES_REQUIRED "tiny_data;tiny_model"
                     ENVIRONMENT "OMP_NUM_THREADS=1"
                     PASS_REGULAR_EXPRESSION "--surface-particles 40,fluid`.*\\| set \\| scenes \\| tiny-model \\| tiny-gns \\(40 surface particles\\) \\| tiny-gns \\(as many surface particles as fluid\\) \\|.*Graph edges of the largest step.*\\| tiny \\(test\\) \\| 1 \\| [0-9]+ \\| [0-9]+ \\| [0-9]+ \\|.*written: ev/sp.md, ev/sp.json, ev/sp.surface_particles.png")
add_test(NAME cli.evaluate_surface_particles_need_a_baseline
         COMMAND surfsup evaluate --models build/tmp/tiny-model.h5 --sets data/tiny:test --surface-particles 500 -o ev/none
         WORKING_DIRECTORY ${pipeline})
set_tests_properties(cli.evaluate_surface_particles_need_a_baseline PROPERTIES LABELS fast FIXTURES_REQUIRED "tiny_data;tiny_model"
                     PASS_REGULAR_EXPRESSION "error: --surface-particles: none of --models is a GNS baseline")
add_test(NAME cli.evaluate_surface_particles_bad_count
         COMMAND surfsup evaluate --models build/tmp/tiny-model.h5 --sets data/tiny:test --surface-particles 500,many -o ev/none
         WORKING_DIRECTORY ${pipeline})
set_tests_properties(cli.evaluate_surface_particles_bad_count PROPERTIES LABELS fast FIXTURES_REQUIRED "tiny_data;tiny_model"
                     PASS_REGULAR_EXPRESSION "error: --surface-particles: 'many' is neither a count from 1 to 1e8 nor 'fluid'")
# A rollout asked for fewer steps than its truth's free-fall window is measured over the steps it ran.
add_test(NAME cli.rollout_free_fall_window
         COMMAND bash -c "$<TARGET_FILE:surfsup> simulate ${CMAKE_CURRENT_SOURCE_DIR}/free_fall_scene.toml -o free_fall.h5 && $<TARGET_FILE:surfsup> rollout --model build/tmp/tiny-model.h5 --data free_fall.h5 --steps 12 -o free_fall_rollout.h5"
         WORKING_DIRECTORY ${pipeline})
set_tests_properties(cli.rollout_free_fall_window PROPERTIES LABELS fast FIXTURES_REQUIRED tiny_model
                     ENVIRONMENT "OMP_NUM_THREADS=1"
                     PASS_REGULAR_EXPRESSION "free-fall window \\(frames 0-12, nothing within R of the truth's water\\): centre of mass at [-0-9.]+ g \\(truth (0\\.99[0-9]|1\\.00[0-9]) g\\), mean Chamfer [0-9.e+-]+ m")
add_test(NAME cli.tiny_free_fall COMMAND surfsup free-fall --model build/tmp/tiny-model.h5 --set data/tiny:test --min-window 3
         WORKING_DIRECTORY ${pipeline})
set_tests_properties(cli.tiny_free_fall PROPERTIES LABELS fast FIXTURES_REQUIRED "tiny_data;tiny_model"
                     ENVIRONMENT "OMP_NUM_THREADS=1"
                     PASS_REGULAR_EXPRESSION "\\| scene \\| window \\| truth \\| one step \\| with noise \\| configuration c \\| history k \\| fixed point c / \\(1 - k\\) \\| rollout \\|.*(\\| mean of [0-9]+ \\||no scene of the first)")
add_test(NAME cli.tiny_probe COMMAND surfsup probe --model build/tmp/tiny-model.h5 --speeds 1,5 --distances 0.1,0,-0.05
         WORKING_DIRECTORY ${pipeline})
set_tests_properties(cli.tiny_probe PROPERTIES LABELS fast FIXTURES_REQUIRED tiny_model
                     PASS_REGULAR_EXPRESSION "z\\+ wall \\(z = 1.5 m\\).*\\| 1 m/s \\| 5 m/s \\|\n\\|---:\\|---:\\|---:\\|\n\\| 0.1 \\| [-+][0-9.]+ \\| [-+][0-9.]+ \\|\n\\| 0 \\|.*\n\\| -0.05 \\|")
add_test(NAME cli.probe_corner COMMAND surfsup probe --model build/tmp/tiny-model.h5 --wall y- --height 0.04 --speeds 5
         WORKING_DIRECTORY ${pipeline})
set_tests_properties(cli.probe_corner PROPERTIES LABELS fast FIXTURES_REQUIRED tiny_model
                     PASS_REGULAR_EXPRESSION "sliding along the floor 0.04 m above it at the y- wall \\(y = 0 m\\).*\\| 5 m/s \\|\n\\|---:\\|---:\\|\n\\| 0.2 \\| [-+][0-9.]+ \\|")
add_test(NAME cli.probe_surface
         COMMAND surfsup probe --model build/tmp/tiny-model.h5 --wall z- --speeds 1 --distances 1
                 --surface ${PROJECT_SOURCE_DIR}/problems/surfaces/sphere.toml
         WORKING_DIRECTORY ${pipeline})
set_tests_properties(cli.probe_surface PROPERTIES LABELS fast FIXTURES_REQUIRED tiny_model
                     PASS_REGULAR_EXPRESSION "z- wall \\(z = 0 m\\), surface .*sphere.toml;.*\n\\| 1 \\| [-+][0-9.]+ \\|")
add_test(NAME cli.probe_height_at_lid COMMAND surfsup probe --model build/tmp/tiny-model.h5 --wall z+ --height 0.04
         WORKING_DIRECTORY ${pipeline})
set_tests_properties(cli.probe_height_at_lid PROPERTIES LABELS fast FIXTURES_REQUIRED tiny_model
                     PASS_REGULAR_EXPRESSION "--height: only for a side wall \\(x-, x\\+, y- or y\\+\\), not 'z\\+'")
add_test(NAME cli.probe_bad_wall COMMAND surfsup probe --model build/tmp/tiny-model.h5 --wall w+ WORKING_DIRECTORY ${pipeline})
set_tests_properties(cli.probe_bad_wall PROPERTIES LABELS fast FIXTURES_REQUIRED tiny_model
                     PASS_REGULAR_EXPRESSION "--wall: 'w\\+' is not one of x-, x\\+, y-, y\\+, z- or z\\+")

# fit-sdf on the funnel mesh of cli.mesh_funnel: a short fit with its report, then a resume.
set_tests_properties(cli.mesh_funnel PROPERTIES FIXTURES_SETUP funnel_mesh)
add_test(NAME cli.fit_sdf_clean COMMAND ${CMAKE_COMMAND} -E rm -rf ${cli_out}/funnel_sdf.h5 ${cli_out}/funnel_sdf_report)
set_tests_properties(cli.fit_sdf_clean PROPERTIES LABELS fast FIXTURES_SETUP fit_sdf_clean)
add_test(NAME cli.fit_sdf
         COMMAND surfsup fit-sdf ${cli_out}/funnel.ply -o ${cli_out}/funnel_sdf.h5 --width 16 --depth 2 --steps 60
                 --batch 256 --omega 10)
set_tests_properties(cli.fit_sdf PROPERTIES LABELS fast FIXTURES_REQUIRED "funnel_mesh;fit_sdf_clean" FIXTURES_SETUP fit_sdf
                     PASS_REGULAR_EXPRESSION "closed: sign from pseudo-normals.*funnel_sdf.h5: 2 x 16 SIREN after 60 steps .*mean \\|F - d\\| [0-9.]+ mm within 5 cm.*report in .*funnel_sdf_report/fit_report.md")
# The report's command names every setting, so that it reproduces the fit.
add_test(NAME cli.fit_sdf_report_command
         COMMAND grep -F -- "funnel_sdf.h5 --width 16 --depth 2 --steps 60 --batch 256 --omega 10 --seed 1 --normal-weight 0.05 --eikonal-weight 0.05`"
                 ${cli_out}/funnel_sdf_report/fit_report.md)
set_tests_properties(cli.fit_sdf_report_command PROPERTIES LABELS fast FIXTURES_REQUIRED fit_sdf)
add_test(NAME cli.fit_sdf_resume
         COMMAND surfsup fit-sdf ${cli_out}/funnel.ply -o ${cli_out}/funnel_sdf.h5 --width 16 --depth 2 --steps 80
                 --batch 256 --omega 10 --resume)
# --steps is part of the fit's settings (the learning-rate schedule spans it): another count refuses.
set_tests_properties(cli.fit_sdf_resume PROPERTIES LABELS fast FIXTURES_REQUIRED fit_sdf
                     PASS_REGULAR_EXPRESSION "the fit was started with other settings \\(width=16 depth=2 omegas=10,10 steps=60")

# MPI through the CLI (tests/apps/mpi_test.sh): mpirun -n 2 against one process for generate,
# train, a sweep and a landscape, and bad input on one rank. Only where CMake found MPI.
if(MPI_C_FOUND AND MPIEXEC_EXECUTABLE)
  add_test(NAME cli.mpi_two_ranks
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mpi_test.sh $<TARGET_FILE:surfsup> ${MPIEXEC_EXECUTABLE}
                   ${CMAKE_BINARY_DIR}/tests/design/tiny_model.h5 ${PROJECT_SOURCE_DIR}/tests/design/c_example_problem.toml
                   ${PROJECT_SOURCE_DIR}/problems/datasets/tiny.toml ${PROJECT_SOURCE_DIR}/problems/training/tiny.toml
                   ${cli_out}/mpi
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(cli.mpi_two_ranks PROPERTIES LABELS "fast;mpi" FIXTURES_REQUIRED design_tiny_model TIMEOUT 300
                       RUN_SERIAL TRUE)
endif()

# kill -9 anywhere, then resume (tests/apps/kill9_test.sh): 20 random kill points per command,
# every result equal to an uninterrupted run's. Slow (a few minutes).
add_test(NAME cli.kill9_resume
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/kill9_test.sh $<TARGET_FILE:surfsup> ${CMAKE_BINARY_DIR}/tests/design/tiny_model.h5
                 ${PROJECT_SOURCE_DIR}/tests/design/c_example_problem.toml ${PROJECT_SOURCE_DIR}/problems/datasets/tiny.toml
                 ${PROJECT_SOURCE_DIR}/problems/training/tiny.toml ${cli_out}/kill9 20
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(cli.kill9_resume PROPERTIES LABELS slow FIXTURES_REQUIRED design_tiny_model TIMEOUT 1800)

# A shape family's samples from a tiny furniture library (issue "DeepSDF latent-code design"):
# selection by name, the held-out split, resume (the second run samples nothing), family.json and
# ATTRIBUTION.md; a library that is not there names the package that provides the real ones.
set(sdf_family ${cli_out}/sdf_family)
file(MAKE_DIRECTORY ${sdf_family})
add_test(NAME cli.sdf_samples_tiny
         COMMAND bash -c "rm -rf sdf_tiny && python3 ${CMAKE_CURRENT_SOURCE_DIR}/make_tiny_sh3f.py tiny-lib.sh3f && cp ${CMAKE_CURRENT_SOURCE_DIR}/tiny_chairs.toml . && $<TARGET_FILE:surfsup> sdf-samples tiny_chairs.toml --list && $<TARGET_FILE:surfsup> sdf-samples tiny_chairs.toml && $<TARGET_FILE:surfsup> sdf-samples tiny_chairs.toml && grep -c Test.Maker sdf_tiny/ATTRIBUTION.md && grep -o '\"split\": \"held_out\"' sdf_tiny/family.json && ls sdf_tiny/tiny-lib-001-chair.obj sdf_tiny/tiny-lib-002-stool.h5 && sed -i 's/tiny-lib.sh3f/gone.sh3f/' tiny_chairs.toml && ! $<TARGET_FILE:surfsup> sdf-samples tiny_chairs.toml"
         WORKING_DIRECTORY ${sdf_family})
set_tests_properties(cli.sdf_samples_tiny PROPERTIES LABELS fast ENVIRONMENT "OMP_NUM_THREADS=1" FIXTURES_SETUP tiny_sdf_samples
                     PASS_REGULAR_EXPRESSION "tiny-lib-001-chair +train +tiny-lib #1 \"Chair\" by Test Maker \\(40 x 40 x 90 cm\\).*tiny-lib-002-stool +held_out.*tiny_chairs: 2 pieces \\(1 for training, 1 held out\\).*tiny_chairs: 2 shapes \\(1 for training, 1 held out\\): 2 sampled, 0 already there.*: 0 sampled, 2 already there.*\"split\": \"held_out\".*error: tiny_chairs.toml: library gone.sh3f does not exist .*scripts/setup --furniture")
# Training the tiny family: the report's files, then --resume to more steps.
add_test(NAME cli.train_sdf_tiny
         COMMAND bash -c "rm -rf tiny_family && sed 's/gone.sh3f/tiny-lib.sh3f/' tiny_chairs.toml > train.toml && $<TARGET_FILE:surfsup> train-sdf train.toml && ls tiny_family/README.md tiny_family/report.json tiny_family/training.png tiny_family/held_out.png tiny_family/curves.png && grep -q '\"report_resolution\": 24' tiny_family/report.json && grep -q 'min_thickness=0.01 domain=200 in' tiny_family/report.json && grep -q domain_lo sdf_tiny/family.json && $<TARGET_FILE:surfsup> train-sdf train.toml --resume --steps 80 && ! $<TARGET_FILE:surfsup> train-sdf train.toml"
         WORKING_DIRECTORY ${sdf_family})
set_tests_properties(cli.train_sdf_tiny PROPERTIES LABELS fast ENVIRONMENT "OMP_NUM_THREADS=1" FIXTURES_REQUIRED tiny_sdf_samples
                     PASS_REGULAR_EXPRESSION "tiny_chairs.h5: 60 steps; reconstruction \\(Chamfer / box diagonal\\): training shapes [0-9.]+ % \\(worst [0-9.]+ %\\), held out [0-9.]+ %.*tiny_family/README.md.*tiny_chairs.h5: 80 steps.*error: tiny_family/tiny_chairs.h5 exists; pass --resume")
