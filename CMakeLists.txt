cmake_minimum_required(VERSION 3.25)
project(dpa VERSION 0.1.0 DESCRIPTION "Discover, Plan, Act: learn a symbolic PPDDL model from experience" LANGUAGES CXX)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(dpa_is_top_level ${PROJECT_IS_TOP_LEVEL})
option(DPA_BUILD_TESTS "Build the Catch2 tests" ${dpa_is_top_level})
option(DPA_BUILD_EXAMPLES "Build the example programs" ${dpa_is_top_level})
option(DPA_BUILD_BENCHMARKS "Build the Google Benchmark programs" ${dpa_is_top_level})
option(DPA_USE_OPENMP "Parallelize independent work with OpenMP when it is available" ON)
option(DPA_BUILD_FUZZERS "Build libFuzzer targets (clang only)" OFF)
# For this project's own programs only (the installed target never carries it): code generation for
# the building machine's CPU, about 1.4x faster abstraction on an AVX-512 machine. Contraction into
# fused multiply-adds stays off, so a native build computes what a portable one does up to the
# summation order of Eigen's wider vectors (rounding-level differences in the last digits).
option(DPA_NATIVE_ARCH "Compile the examples, benchmarks and tests with -march=native (no FP contraction)" OFF)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(fmt 9 REQUIRED)
find_package(Threads REQUIRED)
if(DPA_USE_OPENMP)
  find_package(OpenMP COMPONENTS CXX)
endif()

add_library(dpa INTERFACE)
add_library(dpa::dpa ALIAS dpa)
target_compile_features(dpa INTERFACE cxx_std_20)
target_include_directories(dpa INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(dpa INTERFACE Eigen3::Eigen fmt::fmt-header-only Threads::Threads)
if(DPA_USE_OPENMP AND OpenMP_CXX_FOUND)
  target_link_libraries(dpa INTERFACE OpenMP::OpenMP_CXX)
  set(DPA_WITH_OPENMP ON)
else()
  set(DPA_WITH_OPENMP OFF)
endif()

# Warnings for everything this project compiles (not for the consumers of the installed target).
add_library(dpa_warnings INTERFACE)
target_compile_options(dpa_warnings INTERFACE -Wall -Wextra -Wpedantic)

if(DPA_NATIVE_ARCH)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag("-march=native" dpa_has_march_native)
  if(NOT dpa_has_march_native)
    message(FATAL_ERROR "DPA_NATIVE_ARCH is ON but ${CMAKE_CXX_COMPILER_ID} does not accept -march=native")
  endif()
  add_compile_options(-march=native -ffp-contract=off)
  # GCC 12 warns inside its own AVX-512 intrinsics when Eigen's GEMM uses them (a false positive).
  add_compile_options($<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
  add_compile_definitions(DPA_NATIVE_ARCH_BUILD=1)
endif()

# Where tests and benchmarks look for the published reference dataset (overridable at run time
# with the DPA_REFERENCE_DATA environment variable). It is never copied into the project.
set(DPA_REFERENCE_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "The shared reference data folder")

install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS dpa EXPORT dpaTargets)
install(EXPORT dpaTargets NAMESPACE dpa:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dpa)
configure_package_config_file(cmake/dpaConfig.cmake.in ${PROJECT_BINARY_DIR}/dpaConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dpa)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/dpaConfigVersion.cmake COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
install(FILES ${PROJECT_BINARY_DIR}/dpaConfig.cmake ${PROJECT_BINARY_DIR}/dpaConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dpa)

if(DPA_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(DPA_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(DPA_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
