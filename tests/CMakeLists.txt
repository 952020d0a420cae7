# One test program per layer (tests/<layer>/*.cpp), each linked with a shared Catch2 main, plus a
# build-only check that every public header compiles on its own.
find_package(Catch2 2 REQUIRED)
include(Catch)

add_library(dpa_catch_main OBJECT main.cpp)
target_link_libraries(dpa_catch_main PUBLIC Catch2::Catch2)

add_library(dpa_test_support INTERFACE)
target_include_directories(dpa_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(dpa_test_support INTERFACE DPA_REFERENCE_DATA_DIR="${DPA_REFERENCE_DATA_DIR}"
                                                     DPA_EXAMPLE_MAPS_DIR="${PROJECT_SOURCE_DIR}/examples/maps")
target_link_libraries(dpa_test_support INTERFACE dpa::dpa dpa_warnings Catch2::Catch2)

# Optional oracle: libsvm (linked by the learner tests only; the definition is global so that every
# test program compiles with the same flags and can share one precompiled header).
find_library(DPA_LIBSVM svm)
find_path(DPA_LIBSVM_INCLUDE libsvm/svm.h)
if(DPA_LIBSVM AND DPA_LIBSVM_INCLUDE)
  target_compile_definitions(dpa_test_support INTERFACE DPA_HAVE_LIBSVM=1)
endif()

# Each layer's test files compile as one translation unit (each file's content is in a namespace
# named after it): the tests' build time is mostly the same templates instantiated and optimized again
# per file, which one unit does once (figures in examples/results/README.md, "Building and testing the
# project"). Off for quick rebuilds of one file while working on it.
option(DPA_UNITY_TESTS "Compile each test layer as one translation unit" ON)

function(dpa_add_layer_tests layer)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${layer}/*.cpp)
  if(NOT sources)
    return()
  endif()
  set(target dpa_tests_${layer})
  add_executable(${target} ${sources} $<TARGET_OBJECTS:dpa_catch_main>)
  target_link_libraries(${target} PRIVATE dpa_test_support ${ARGN})
  set_target_properties(${target} PROPERTIES UNITY_BUILD ${DPA_UNITY_TESTS} UNITY_BUILD_BATCH_SIZE 0)
  catch_discover_tests(${target} TEST_PREFIX "${layer}: " PROPERTIES TIMEOUT 600
    DISCOVERY_TIMEOUT 60)
endfunction()

dpa_add_layer_tests(core)
dpa_add_layer_tests(learn)
dpa_add_layer_tests(ppddl)
dpa_add_layer_tests(planning)
dpa_add_layer_tests(abstraction)
dpa_add_layer_tests(options)
dpa_add_layer_tests(envs)
dpa_add_layer_tests(io)
dpa_add_layer_tests(agent)
if(TARGET dpa_tests_learn AND DPA_LIBSVM AND DPA_LIBSVM_INCLUDE)
  target_link_libraries(dpa_tests_learn PRIVATE ${DPA_LIBSVM})
endif()

# Every header of include/ compiles alone: one generated translation unit per header, built as part
# of the tests (a header that misses an include fails the build). The sanitizer preset skips it: it
# checks the same text and costs a compile per header.
option(DPA_HEADER_CHECK "Compile every public header on its own" ON)
if(DPA_HEADER_CHECK)
file(GLOB_RECURSE dpa_public_headers CONFIGURE_DEPENDS RELATIVE ${PROJECT_SOURCE_DIR}/include
  ${PROJECT_SOURCE_DIR}/include/dpa/*.hpp)
set(header_units)
foreach(header IN LISTS dpa_public_headers)
  string(MAKE_C_IDENTIFIER "${header}" id)
  set(unit ${CMAKE_CURRENT_BINARY_DIR}/header_check/${id}.cpp)
  file(CONFIGURE OUTPUT ${unit} CONTENT "#include <${header}>\n#include <${header}>  // and the include guard works\n")
  list(APPEND header_units ${unit})
endforeach()
add_library(dpa_header_check OBJECT ${header_units})
target_link_libraries(dpa_header_check PRIVATE dpa::dpa dpa_warnings)
target_compile_options(dpa_header_check PRIVATE -O0)
endif()
# The file input and output without POSIX (DPA_NO_POSIX), as on a system without <unistd.h>.
add_executable(dpa_portable_files portable/portable_files.cpp)
target_link_libraries(dpa_portable_files PRIVATE dpa::dpa dpa_warnings)
add_test(NAME "core: file input and output work with the standard library alone (DPA_NO_POSIX)"
         COMMAND dpa_portable_files ${CMAKE_CURRENT_BINARY_DIR}/portable-files)
add_subdirectory(fuzz)

# The build revision that experiments record (cmake/build-revision.cmake) tells a clean tree from a
# changed one, untracked sources included.
find_package(Git QUIET)
if(GIT_EXECUTABLE)
  add_test(NAME "cmake: the build revision marks changed and untracked sources dirty"
           COMMAND ${CMAKE_COMMAND} -DGIT_EXECUTABLE=${GIT_EXECUTABLE} -DSCRIPT=${PROJECT_SOURCE_DIR}/cmake/build-revision.cmake
                   -DWORK=${CMAKE_CURRENT_BINARY_DIR}/build-revision-test -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/build_revision.cmake)
endif()

# ---- misuse tests (tests/misuse/*.cpp) ------------------------------------------------------------
# A policy that breaks its contract is refused at compile time by a static_assert that names the
# missing piece (core/concepts.hpp). Each file instantiates AbstractionType or DiscoverPlanActType
# with one bad policy; its test runs the compiler with -fsyntax-only on it (the library's include
# paths and OpenMP flag, nothing linked) and passes when the output holds the expected message.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  # Eigen's include folders, one -I each once COMMAND_EXPAND_LISTS splits the joined list ($<SEMICOLON>
  # keeps the separator out of this list variable until then).
  set(dpa_misuse_flags -std=c++20 -fsyntax-only -I${PROJECT_SOURCE_DIR}/include
      "-I$<JOIN:$<TARGET_PROPERTY:Eigen3::Eigen,INTERFACE_INCLUDE_DIRECTORIES>,$<SEMICOLON>-I>")
  if(DPA_WITH_OPENMP)
    separate_arguments(dpa_misuse_openmp NATIVE_COMMAND "${OpenMP_CXX_FLAGS}")
    list(APPEND dpa_misuse_flags ${dpa_misuse_openmp})
    foreach(dir IN LISTS OpenMP_CXX_INCLUDE_DIRS)
      list(APPEND dpa_misuse_flags -I${dir})
    endforeach()
  endif()
  # GCC: "static assertion failed: <message>"; clang: "static_assert failed due to requirement '...' \"<message>\"".
  function(dpa_add_misuse_test what source message)
    set(name "misuse: ${what} is refused by a static_assert naming it")
    add_test(NAME "${name}"
             COMMAND ${CMAKE_CXX_COMPILER} ${dpa_misuse_flags} ${CMAKE_CURRENT_SOURCE_DIR}/misuse/${source}
             COMMAND_EXPAND_LISTS)
    set_tests_properties("${name}" PROPERTIES PASS_REGULAR_EXPRESSION "static.assert(ion)? failed[^\n]*${message}"
                                              LABELS misuse TIMEOUT 300)
  endfunction()
  dpa_add_misuse_test("a move-only classifier" move_only_classifier.cpp
                      "ProbabilisticClassifier: must be copy-constructible")
  dpa_add_misuse_test("a density estimator without marginal" density_without_marginal.cpp
                      "DensityEstimator: missing [^\n]*`marginal\\(std::span<const int>\\)` returning the same type")
  dpa_add_misuse_test("a goal selector without select" goal_selector_without_select.cpp
                      "GoalSelector: missing `std::optional<State> select\\(const Experience&, Rng&\\)`")
  dpa_add_misuse_test("a model builder whose Model is not a SymbolicModel" builder_without_symbolic_model.cpp
                      "DiscoverPlanAct: the abstraction's Model must be abstraction::SymbolicModel<Classifier, Density>")
endif()
# ---- end of misuse tests --------------------------------------------------------------------------
