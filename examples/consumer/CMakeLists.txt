# A downstream project: builds against an installed dpa with find_package.
cmake_minimum_required(VERSION 3.25)
project(dpa_consumer LANGUAGES CXX)
find_package(dpa CONFIG REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE dpa::dpa)
