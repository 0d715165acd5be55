find_package(FastFloat REQUIRED)
coreg_library(io SOURCES src/pose.cpp src/json_fields.cpp src/text_table.cpp src/point_file.cpp src/pcl_reader.cpp src/cloud_file.cpp
              src/transform_file.cpp src/output_file.cpp)
target_link_libraries(coreg_io PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
                      PRIVATE FastFloat::fast_float pcl_io pcl_common)
target_include_directories(coreg_io SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(coreg_io PRIVATE ${PCL_DEFINITIONS})
