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
