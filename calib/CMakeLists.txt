coreg_library(calib SOURCES src/circle.cpp src/kinematic.cpp src/cooperative.cpp)
target_link_libraries(coreg_calib PUBLIC coreg::robot coreg::io coreg::grid coreg::registration PRIVATE Ceres::ceres)
