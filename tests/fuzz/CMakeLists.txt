# The PPDDL parser under hostile input. Always: a ctest that runs the parser over the broken files
# in tests/ppddl/corpus (each must be refused with a positioned dpa::Error) and the reference files
# through the fuzz target's write/parse fixed-point check. With DPA_BUILD_FUZZERS and clang: the
# libFuzzer target itself. Run it with a scratch folder first (libFuzzer writes new inputs into the
# first folder): dpa_fuzz_ppddl_parser /tmp/ppddl-fuzz <source>/tests/ppddl/corpus
add_executable(dpa_ppddl_corpus ppddl_parser_fuzz.cpp corpus_main.cpp)
target_link_libraries(dpa_ppddl_corpus PRIVATE dpa::dpa dpa_warnings)

set(dpa_ppddl_corpus_dir ${CMAKE_CURRENT_SOURCE_DIR}/../ppddl/corpus)
add_test(NAME "ppddl: the parser refuses every file of the broken corpus"
  COMMAND dpa_ppddl_corpus --expect-error ${dpa_ppddl_corpus_dir})
set(dpa_reference_ppddl ${DPA_REFERENCE_DATA_DIR}/s2s-treasure-game/reference-domain.ppddl
  ${DPA_REFERENCE_DATA_DIR}/s2s-treasure-game/reference-problem.ppddl)
if(EXISTS ${DPA_REFERENCE_DATA_DIR}/s2s-treasure-game/reference-domain.ppddl)
  add_test(NAME "ppddl: the reference files are a fixed point of write after parse"
    COMMAND dpa_ppddl_corpus ${dpa_reference_ppddl})
endif()

if(DPA_BUILD_FUZZERS)
  if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    add_executable(dpa_fuzz_ppddl_parser ppddl_parser_fuzz.cpp)
    target_link_libraries(dpa_fuzz_ppddl_parser PRIVATE dpa::dpa dpa_warnings)
    target_compile_options(dpa_fuzz_ppddl_parser PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(dpa_fuzz_ppddl_parser PRIVATE -fsanitize=fuzzer,address,undefined)
  else()
    message(STATUS "dpa: the PPDDL fuzz target needs clang (libFuzzer); skipped with ${CMAKE_CXX_COMPILER_ID}")
  endif()
endif()
