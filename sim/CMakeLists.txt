coreg_library(sim SOURCES src/simulate.cpp)
target_link_libraries(coreg_sim PUBLIC coreg::grid coreg::calib coreg::robot coreg::io)
