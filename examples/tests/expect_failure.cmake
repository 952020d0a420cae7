# Runs a program that must refuse its input: cmake -DPROGRAM=... -DARGS="a;b" -DEXPECT=regex
#   [-DOUT=folder -DCLEAN_OUT=1] -P expect_failure.cmake
# Passes when the program exits non-zero, its output matches EXPECT, and OUT (when given) holds no
# files afterwards (a refused run leaves nothing half-written behind).
if(DEFINED OUT AND CLEAN_OUT)
  file(REMOVE_RECURSE "${OUT}")
endif()
execute_process(COMMAND "${PROGRAM}" ${ARGS} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
set(all "${out}${err}")
if(rc EQUAL 0)
  message(FATAL_ERROR "expected a failure, the program exited 0:\n${all}")
endif()
if(NOT all MATCHES "${EXPECT}")
  message(FATAL_ERROR "the message does not match '${EXPECT}' (exit ${rc}):\n${all}")
endif()
if(DEFINED OUT AND EXISTS "${OUT}")
  file(GLOB_RECURSE left "${OUT}/*")
  if(left)
    message(FATAL_ERROR "the refused run left files behind: ${left}")
  endif()
endif()
message(STATUS "refused as expected (exit ${rc}): ${all}")
