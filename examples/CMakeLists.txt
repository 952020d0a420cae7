find_package(CLI11 REQUIRED)

# One program per use; each is a small main over the library.
function(dpa_add_example name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE dpa::dpa dpa_warnings CLI11::CLI11 ${ARGN})
endfunction()

file(GLOB dpa_example_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(source IN LISTS dpa_example_sources)
  get_filename_component(name ${source} NAME_WE)
  dpa_add_example(${name})
endforeach()

# The experiment runner records which code produced its results (cmake/build-revision.cmake).
find_package(Git QUIET)
set(dpa_revision_header ${CMAKE_CURRENT_BINARY_DIR}/generated/dpa_build_revision.hpp)
add_custom_target(dpa_build_revision
                  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUT=${dpa_revision_header}
                          -DGIT_EXECUTABLE=${GIT_EXECUTABLE} -P ${PROJECT_SOURCE_DIR}/cmake/build-revision.cmake
                  BYPRODUCTS ${dpa_revision_header}
                  COMMENT "Recording the build revision")
add_dependencies(treasure_game dpa_build_revision)
target_include_directories(treasure_game PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)

# The programs' rule options, parsed as the programs parse them (a Catch2 test of examples/*.hpp).
if(DPA_BUILD_TESTS)
  find_package(Catch2 2 REQUIRED)
  include(Catch)
  add_executable(dpa_tests_examples tests/test_model_rules.cpp $<TARGET_OBJECTS:dpa_catch_main>)
  target_link_libraries(dpa_tests_examples PRIVATE dpa::dpa dpa_warnings CLI11::CLI11 Catch2::Catch2)
  catch_discover_tests(dpa_tests_examples TEST_PREFIX "examples: " PROPERTIES TIMEOUT 60 DISCOVERY_TIMEOUT 60)
endif()

# The main program refuses bad input with a message naming the fault, a non-zero exit and no files
# left behind (examples/tests/expect_exit.cmake).
if(DPA_BUILD_TESTS)
  set(dpa_bad_input_out ${CMAKE_CURRENT_BINARY_DIR}/bad-input)
  file(WRITE ${dpa_bad_input_out}-map/bad.map "name bad\n[grid]\n//L//\n/.?./\n/////\n[objects]\n[links]\n")
  file(WRITE ${dpa_bad_input_out}-file "not a folder\n")
  function(dpa_expect_refusal name expect)
    add_test(NAME "examples: treasure_game refuses ${name}"
             COMMAND ${CMAKE_COMMAND} -DPROGRAM=$<TARGET_FILE:treasure_game> "-DARGS=${ARGN}" "-DEXPECT=${expect}"
                     -DEXIT=nonzero -DOUT=${dpa_bad_input_out}/out -DCLEAN_OUT=1
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/expect_exit.cmake)
  endfunction()
  set(out ${dpa_bad_input_out}/out)
  dpa_expect_refusal("an unknown domain" "unknown domain '7'" run --domain 7 --strategy DB --out ${out})
  dpa_expect_refusal("an unknown strategy" "unknown strategy 'XX'" run --domain 1 --strategy XX --out ${out})
  dpa_expect_refusal("a map file with errors" "bad.map:4:3: unknown grid character '\\?'"
                     run --map ${dpa_bad_input_out}-map/bad.map --strategy DB --out ${out})
  dpa_expect_refusal("a missing map file" "missing.map" run --map ${dpa_bad_input_out}-map/missing.map --strategy DB --out ${out})
  dpa_expect_refusal("zero cycles" "--cycles 0: need at least 1 cycle" run --domain 1 --strategy DB --cycles 0 --out ${out})
  dpa_expect_refusal("an output path that is a file" "cannot create the folder"
                     run --domain 1 --strategy DB --cycles 1 --out ${dpa_bad_input_out}-file/sub)
  dpa_expect_refusal("an unwritable output folder" "cannot create the folder" run --domain 1 --strategy DB --cycles 1 --out /proc/dpa-nope)
  dpa_expect_refusal("a bad shard" "--shard '3/2': need 1 <= k <= n" experiment --shard 3/2 --trials 1 --cycles 1 --out ${out})
  dpa_expect_refusal("an unknown domain in a grid" "unknown domain '9'" experiment --domains 9 --trials 1 --cycles 1 --out ${out})
  dpa_expect_refusal("an unknown strategy in a grid" "unknown strategy 'XX'" experiment --strategies XX --trials 1 --cycles 1 --out ${out})
  dpa_expect_refusal("zero trials" "trials" experiment --trials 0 --cycles 1 --out ${out})
  dpa_expect_refusal("--reuse-sigmoid without --reuse-settings" "--reuse-sigmoid needs --reuse-settings"
                     run --domain 1 --strategy DB --reuse-settings 0 --reuse-sigmoid --out ${out})
  dpa_expect_refusal("--reuse-sigmoid with --reference-rules" "--reuse-sigmoid needs --reuse-settings"
                     run --domain 1 --strategy DB --reuse-sigmoid --reference-rules --out ${out})
  dpa_expect_refusal("--joint-support without --require-support" "require_joint_support needs grounding.require_support"
                     run --domain 1 --strategy DB --no-require-support --joint-support --out ${out})
  dpa_expect_refusal("--observed-support without --require-support" "support_by_observation needs grounding.require_support"
                     run --domain 1 --strategy DB --no-require-support --observed-support --out ${out})
  # --no-require-support alone turns the support rule that refines it off too, instead of refusing.
  add_test(NAME "examples: treasure_game --no-require-support alone also turns --observed-support off"
           COMMAND ${CMAKE_COMMAND} -DPROGRAM=$<TARGET_FILE:treasure_game>
                   "-DARGS=experiment;--out;${out};--print-settings;--no-require-support"
                   "-DEXPECT=planner=astar-hmax-most-likely resolve_conflicts goal_states=5" -DEXIT=0
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/expect_exit.cmake)
  dpa_expect_refusal("a missing folder to compare" "bad-input/none: does not exist"
                     compare ${dpa_bad_input_out}/none ${dpa_bad_input_out}/none)
  # abstract: --previous without the growth bound it is for.
  add_test(NAME "examples: abstract refuses --previous without --reuse-settings"
           COMMAND ${CMAKE_COMMAND} -DPROGRAM=$<TARGET_FILE:abstract>
                   "-DARGS=${dpa_bad_input_out}-file;${dpa_bad_input_out}-file;--out;${out};--reuse-settings;0;--previous;${dpa_bad_input_out}-file;${dpa_bad_input_out}-file"
                   "-DEXPECT=--previous needs --reuse-settings" -DEXIT=nonzero -DOUT=${out} -DCLEAN_OUT=1
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/expect_exit.cmake)
  # run's trace of the check runs, its saved data and its replay pictures agree with what it reports.
  add_test(NAME "examples: treasure_game run writes check-run traces, the data and replay pictures that agree with its report"
           COMMAND ${CMAKE_COMMAND} -DPROGRAM=$<TARGET_FILE:treasure_game> -DOUT=${CMAKE_CURRENT_BINARY_DIR}/run-outputs
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/expect_run_outputs.cmake)
  # The presets reproduce the committed grids' identities: the programs' defaults are the grid of
  # today's defaults, --reference-rules the reference pipeline's.
  add_test(NAME "examples: treasure_game's default rules and novelty babbling are those of the committed grid"
           COMMAND ${CMAKE_COMMAND} -DPROGRAM=$<TARGET_FILE:treasure_game>
                   -DGRID=${CMAKE_CURRENT_SOURCE_DIR}/results/observed-support-starts-domains-1-2-4/grid.txt "-DARGS=--strategies;DB,NB"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/expect_settings.cmake)
  add_test(NAME "examples: treasure_game --reference-rules is the reference presets of the committed grid"
           COMMAND ${CMAKE_COMMAND} -DPROGRAM=$<TARGET_FILE:treasure_game>
                   -DGRID=${CMAKE_CURRENT_SOURCE_DIR}/results/require-support-domains-1-2/grid.txt -DARGS=--reference-rules
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/expect_settings.cmake)
  # experiment --maps: a user's map is a world of its own, and a changed map is another grid.
  add_test(NAME "examples: treasure_game experiment --maps runs a map file as its own world and refuses it once changed"
           COMMAND ${CMAKE_COMMAND} -DPROGRAM=$<TARGET_FILE:treasure_game> -DMAP=${CMAKE_CURRENT_SOURCE_DIR}/maps/domain1.map
                   -DOUT=${CMAKE_CURRENT_BINARY_DIR}/map-grid -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/expect_maps.cmake)
  # The summary's outcome table classifies every complete trial once.
  add_test(NAME "examples: treasure_game experiment summary classifies each trial's outcome"
           COMMAND ${CMAKE_COMMAND} -DPROGRAM=$<TARGET_FILE:treasure_game> -DOUT=${CMAKE_CURRENT_BINARY_DIR}/outcomes
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/expect_outcomes.cmake)
endif()

# Every program at its edges (examples/tests/expect_exit.cmake): a FIFO as input is refused without
# blocking, values whose squares overflow are refused with their place, an output path that is a
# file ends in one line and no abort, a check that fails leaves no files, and an exact probability
# that would outgrow its bound falls back to Monte Carlo.
if(DPA_BUILD_TESTS)
  set(dpa_edge ${CMAKE_CURRENT_BINARY_DIR}/edge)
  set(dpa_inputs ${CMAKE_CURRENT_SOURCE_DIR}/tests/inputs)
  function(dpa_expect_exit name program expect)
    cmake_parse_arguments(E "" "EXIT;FIFO;MAKE_FILE;OUT" "ARGS" ${ARGN})
    set(extra)
    if(DEFINED E_EXIT)
      list(APPEND extra -DEXIT=${E_EXIT})
    endif()
    if(E_FIFO)
      list(APPEND extra -DFIFO=${E_FIFO})
    endif()
    if(E_MAKE_FILE)
      list(APPEND extra -DMAKE_FILE=${E_MAKE_FILE})
    endif()
    if(E_OUT)
      list(APPEND extra -DOUT=${E_OUT} -DCLEAN_OUT=1)
    endif()
    add_test(NAME "examples: ${program} ${name}"
             COMMAND ${CMAKE_COMMAND} -DPROGRAM=$<TARGET_FILE:${program}> -DNAME=${program} "-DARGS=${E_ARGS}"
                     "-DEXPECT=${expect}" -DTIMEOUT=60 ${extra} -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/expect_exit.cmake)
  endfunction()
  set(small ${dpa_inputs}/small-transitions.csv ${dpa_inputs}/small-initiation.csv)
  dpa_expect_exit("refuses a FIFO as input without blocking" dataset_summary "is a FIFO"
                  FIFO ${dpa_edge}/fifo-1 ARGS ${dpa_edge}/fifo-1 ${dpa_inputs}/small-initiation.csv)
  dpa_expect_exit("refuses a FIFO as input without blocking" abstract "is a FIFO" FIFO ${dpa_edge}/fifo-2
                  ARGS ${dpa_inputs}/small-transitions.csv ${dpa_edge}/fifo-2 --out ${dpa_edge}/out-fifo OUT ${dpa_edge}/out-fifo)
  dpa_expect_exit("refuses a FIFO as input without blocking" plan "is a FIFO" FIFO ${dpa_edge}/fifo-3
                  ARGS ${dpa_edge}/fifo-3 ${dpa_inputs}/coin-flips-problem.ppddl)
  dpa_expect_exit("refuses state values whose squares overflow, with their place" abstract
                  "huge-values-transitions.csv:2:[0-9]+ \\(column 's_0'\\).*beyond the limit"
                  ARGS ${dpa_inputs}/huge-values-transitions.csv ${dpa_inputs}/huge-values-initiation.csv
                       --out ${dpa_edge}/out-huge OUT ${dpa_edge}/out-huge)
  dpa_expect_exit("refuses an output folder that is a file, before any work" abstract "is a regular file, not a folder"
                  MAKE_FILE ${dpa_edge}/a-file ARGS ${small} --out ${dpa_edge}/a-file)
  dpa_expect_exit("refuses an output folder under a file" treasure_game_play "a-file-2 is a regular file, not a folder"
                  MAKE_FILE ${dpa_edge}/a-file-2 ARGS collect --domain 1 --eps 1 --steps 5 --out ${dpa_edge}/a-file-2/sub)
  dpa_expect_exit("checks --svg-vars before it writes anything" abstract "--svg-vars 0,99: variable 99 is outside"
                  ARGS ${small} --out ${dpa_edge}/out-svg --svg ${dpa_edge}/out-svg/svg --svg-vars 0,99 OUT ${dpa_edge}/out-svg)
  dpa_expect_exit("refuses a negative thread count" abstract "--threads -5: must be >= 0"
                  ARGS ${small} --out ${dpa_edge}/out-threads --threads -5)
  dpa_expect_exit("estimates by Monte Carlo where the exact probability outgrows its bound" plan
                  "not computed exactly.*--max-belief-states" EXIT 0
                  ARGS ${dpa_inputs}/coin-flips-domain.ppddl ${dpa_inputs}/coin-flips-problem.ppddl --max-belief-states 100000)
endif()
