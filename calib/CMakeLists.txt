coreg_library(calib SOURCES src/circle.cpp src/kinematic.cpp)
target_link_libraries(coreg_calib PUBLIC coreg::robot coreg::io PRIVATE coreg::registration Ceres::ceres)
