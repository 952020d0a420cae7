# The presets reproduce the committed grids' identities: the settings line `treasure_game experiment
# --print-settings ARGS` prints must equal the settings line of a results folder's grid.txt.
#   cmake -DPROGRAM=... -DGRID=path/to/grid.txt "-DARGS=..." -P expect_settings.cmake
file(STRINGS "${GRID}" expected REGEX "^settings: ")
if(NOT expected)
  message(FATAL_ERROR "${GRID}: no settings line")
endif()
execute_process(COMMAND "${PROGRAM}" experiment --out "${CMAKE_CURRENT_BINARY_DIR}/unused" --print-settings ${ARGS}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err OUTPUT_STRIP_TRAILING_WHITESPACE)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "--print-settings failed (exit ${rc}):\n${out}${err}")
endif()
if(EXISTS "${CMAKE_CURRENT_BINARY_DIR}/unused")
  message(FATAL_ERROR "--print-settings created its --out folder")
endif()
if(NOT out STREQUAL expected)
  message(FATAL_ERROR "the settings differ from ${GRID}:\n  program: ${out}\n  grid:    ${expected}")
endif()
message(STATUS "${out}")
