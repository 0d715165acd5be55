# The paper-like test cell: a library for the tests and a program that writes datasets/paper-cell.
add_library(coreg_paper_cell STATIC paper_cell.cpp)
target_include_directories(coreg_paper_cell PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(coreg_paper_cell PUBLIC coreg::io)
set_target_properties(coreg_paper_cell PROPERTIES POSITION_INDEPENDENT_CODE ON)
coreg_warnings(coreg_paper_cell)

add_executable(coreg-make-paper-cell make_paper_cell.cpp)
target_link_libraries(coreg-make-paper-cell PRIVATE coreg_paper_cell CLI11::CLI11)
coreg_warnings(coreg-make-paper-cell)
