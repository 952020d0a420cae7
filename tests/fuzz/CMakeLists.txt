# The PPDDL parser under hostile input. Always: a ctest that runs the parser over the broken files
# in tests/ppddl/corpus (each must be refused with a positioned dpa::Error) and the reference files
# through the fuzz target's write/parse fixed-point check. With DPA_BUILD_FUZZERS and clang: the
# libFuzzer target itself. Run it with a scratch folder first (libFuzzer writes new inputs into the
# first folder): dpa_fuzz_ppddl_parser /tmp/ppddl-fuzz <source>/tests/ppddl/corpus
add_executable(dpa_ppddl_corpus ppddl_parser_fuzz.cpp corpus_main.cpp)
target_link_libraries(dpa_ppddl_corpus PRIVATE dpa::dpa dpa_warnings)
target_compile_definitions(dpa_ppddl_corpus PRIVATE DPA_CORPUS_PPDDL)

set(dpa_ppddl_corpus_dir ${CMAKE_CURRENT_SOURCE_DIR}/../ppddl/corpus)
add_test(NAME "ppddl: the parser refuses every file of the broken corpus"
  COMMAND dpa_ppddl_corpus --expect-error ${dpa_ppddl_corpus_dir})
set(dpa_reference_ppddl ${DPA_REFERENCE_DATA_DIR}/s2s-treasure-game/reference-domain.ppddl
  ${DPA_REFERENCE_DATA_DIR}/s2s-treasure-game/reference-problem.ppddl)
if(EXISTS ${DPA_REFERENCE_DATA_DIR}/s2s-treasure-game/reference-domain.ppddl)
  add_test(NAME "ppddl: the reference files are a fixed point of write after parse"
    COMMAND dpa_ppddl_corpus ${dpa_reference_ppddl})
endif()

# The dataset CSV reader the same way: the broken files of tests/core/csv-corpus are each refused
# with a positioned, short, printable message, and valid tables are a fixed point of format∘parse.
add_executable(dpa_csv_corpus csv_fuzz.cpp corpus_main.cpp)
target_link_libraries(dpa_csv_corpus PRIVATE dpa::dpa dpa_warnings)
target_compile_definitions(dpa_csv_corpus PRIVATE DPA_CORPUS_CSV)
add_test(NAME "csv: the reader refuses every file of the broken corpus"
  COMMAND dpa_csv_corpus --expect-error ${CMAKE_CURRENT_SOURCE_DIR}/../core/csv-corpus)
add_test(NAME "csv: valid tables are a fixed point of format after parse"
  COMMAND dpa_csv_corpus ${PROJECT_SOURCE_DIR}/examples/tests/inputs/small-transitions.csv
          ${PROJECT_SOURCE_DIR}/examples/tests/inputs/small-initiation.csv)

if(DPA_BUILD_FUZZERS)
  if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    add_executable(dpa_fuzz_csv csv_fuzz.cpp)
    target_link_libraries(dpa_fuzz_csv PRIVATE dpa::dpa dpa_warnings)
    target_compile_options(dpa_fuzz_csv PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(dpa_fuzz_csv PRIVATE -fsanitize=fuzzer,address,undefined)
    add_executable(dpa_fuzz_ppddl_parser ppddl_parser_fuzz.cpp)
    target_link_libraries(dpa_fuzz_ppddl_parser PRIVATE dpa::dpa dpa_warnings)
    target_compile_options(dpa_fuzz_ppddl_parser PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(dpa_fuzz_ppddl_parser PRIVATE -fsanitize=fuzzer,address,undefined)
  else()
    message(STATUS "dpa: the fuzz targets need clang (libFuzzer); skipped with ${CMAKE_CXX_COMPILER_ID}")
  endif()
endif()
