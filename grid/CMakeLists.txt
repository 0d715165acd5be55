coreg_library(grid SOURCES src/cell.cpp src/plan.cpp src/program.cpp)
target_link_libraries(coreg_grid PUBLIC coreg::robot coreg::io)
target_compile_definitions(coreg_grid PRIVATE COREG_GRID_VERSION="${PROJECT_VERSION}")
