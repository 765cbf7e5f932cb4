# surfsup landscape through the CLI with the tiny model: a 2-point grid writes its files; a bad
# --grid is refused with a message naming the spec (exit 1), before any work.
file(MAKE_DIRECTORY ${WORK})
file(READ ${PROBLEM} text)
string(REPLACE "unused-the-test-passes-the-model" "${MODEL}" text "${text}")
file(WRITE ${WORK}/problem.toml "${text}")
execute_process(COMMAND ${EXE} landscape ${WORK}/problem.toml --grid r1=0.1:0.2:2 -o ${WORK}/ls --sph
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT out MATCHES "c_example: 2 points \\(2 computed, 0 resumed\\).*results in .*landscape.md")
  message(FATAL_ERROR "landscape: exit code ${rc}\n${out}\n${err}")
endif()
foreach(f landscape.h5 landscape.csv landscape.png landscape.md summary.json)
  if(NOT EXISTS ${WORK}/ls/${f})
    message(FATAL_ERROR "landscape did not write ${f}")
  endif()
endforeach()
execute_process(COMMAND ${EXE} landscape ${WORK}/problem.toml --grid r1=0.1:0.2:2 -o ${WORK}/ls --resume
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT out MATCHES "2 points \\(0 computed, 2 resumed\\)")
  message(FATAL_ERROR "landscape --resume: exit code ${rc}\n${out}\n${err}")
endif()
execute_process(COMMAND ${EXE} landscape ${WORK}/problem.toml --grid r9=0.1:0.2:2 -o ${WORK}/bad
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 1 OR NOT err MATCHES "--grid 'r9=0.1:0.2:2': 'r9' is not a free parameter of .*problem.toml \\(free: r1, r2\\)")
  message(FATAL_ERROR "bad --grid: exit code ${rc}\n${err}")
endif()
if(EXISTS ${WORK}/bad)
  message(FATAL_ERROR "a refused landscape left an output folder")
endif()
