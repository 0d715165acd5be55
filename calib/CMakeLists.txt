coreg_library(calib SOURCES src/circle.cpp)
target_link_libraries(coreg_calib PUBLIC coreg::robot coreg::io)
