coreg_library(robot SOURCES src/kinematics.cpp)
target_link_libraries(coreg_robot PUBLIC coreg::io)
