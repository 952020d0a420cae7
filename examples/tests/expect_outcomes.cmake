# Runs a small experiment and checks its summary.md: cmake -DPROGRAM=... -DOUT=folder -P expect_outcomes.cmake
# Passes when the outcome table has one row per (domain, strategy) whose five outcome counts add up
# to its number of complete trials (every trial is classified exactly once).
file(REMOVE_RECURSE "${OUT}")
execute_process(COMMAND "${PROGRAM}" experiment --domains 1 --strategies AB,DB --trials 2 --cycles 2 --threads 1
                        --out "${OUT}" RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "the experiment failed (exit ${rc}):\n${out}${err}")
endif()
file(READ "${OUT}/summary.md" summary)
foreach(strategy AB DB)
  if(NOT summary MATCHES "\\| domain1 \\| ${strategy} \\| ([0-9]+) \\| ([0-9]+) \\| ([0-9]+) \\| ([0-9]+) \\| ([0-9]+) \\| ([0-9]+) \\|\n")
    message(FATAL_ERROR "no outcome row for domain1 ${strategy} in summary.md:\n${summary}")
  endif()
  math(EXPR sum "${CMAKE_MATCH_2} + ${CMAKE_MATCH_3} + ${CMAKE_MATCH_4} + ${CMAKE_MATCH_5} + ${CMAKE_MATCH_6}")
  if(NOT CMAKE_MATCH_1 EQUAL 2 OR NOT sum EQUAL 2)
    message(FATAL_ERROR "domain1 ${strategy}: ${CMAKE_MATCH_1} complete trials, outcomes adding to ${sum} (both must be 2):\n${summary}")
  endif()
endforeach()
message(STATUS "outcome table consistent:\n${summary}")
