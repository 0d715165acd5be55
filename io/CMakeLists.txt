find_package(FastFloat REQUIRED)
coreg_library(io SOURCES src/json_fields.cpp src/text_table.cpp src/point_file.cpp src/pcd_header.cpp src/cloud_file.cpp
              src/transform_file.cpp src/output_file.cpp src/output_transaction.cpp)
# No PCL here: pcl_io would load VTK and its dependencies into every coreg run. PCD's
# binary_compressed blocks are LZF (liblzf, the library PCL's own copy comes from).
find_package(liblzf REQUIRED)
target_link_libraries(coreg_io PUBLIC coreg::core Eigen3::Eigen nlohmann_json::nlohmann_json
                      PRIVATE FastFloat::fast_float liblzf::liblzf)
# The scanner's per-byte loop (control bytes, quotes) vectorises at -O3 (GCC 12's -O2 leaves it
# scalar: about 400 instructions a CSV row).
set_source_files_properties(src/text_table.cpp PROPERTIES COMPILE_OPTIONS -O3)
