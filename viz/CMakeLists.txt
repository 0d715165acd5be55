coreg_library(viz SOURCES src/canvas.cpp src/figures.cpp src/field.cpp)
target_link_libraries(coreg_viz PUBLIC coreg::io Eigen3::Eigen
                      PRIVATE opencv_core opencv_imgproc opencv_freetype PNG::PNG)
target_include_directories(coreg_viz SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
