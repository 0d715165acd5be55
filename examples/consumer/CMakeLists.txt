# A program built against an installed coreg: find_package(coreg) and link its targets.
cmake_minimum_required(VERSION 3.20)
project(coreg_consumer LANGUAGES CXX)
find_package(coreg 0.1 REQUIRED)
add_executable(coreg_consumer main.cpp)
target_link_libraries(coreg_consumer PRIVATE coreg::registration)
