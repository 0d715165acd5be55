coreg_library(registration SOURCES src/pairs.cpp src/statistics.cpp src/geometry.cpp
              src/estimation.cpp src/cloud.cpp src/nearest.cpp src/kabsch.cpp src/validation.cpp src/compensation.cpp src/result_json.cpp src/uncertainty.cpp)
target_link_libraries(coreg_registration PUBLIC coreg::io PRIVATE pcl_registration pcl_features pcl_filters pcl_sample_consensus pcl_search pcl_kdtree pcl_common)
target_include_directories(coreg_registration SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
# Header-only and private: its include path, not its target, so that coreg's exported targets
# do not name it.
target_include_directories(coreg_registration SYSTEM PRIVATE
                           $<TARGET_PROPERTY:nanoflann::nanoflann,INTERFACE_INCLUDE_DIRECTORIES>)
target_compile_definitions(coreg_registration PRIVATE ${PCL_DEFINITIONS})
# PCL's NDT, GICP and Eigen's SVD, instantiated here, trip GCC 12's flow warnings at -O2
# (false positives inside the library headers).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(src/cloud.cpp PROPERTIES COMPILE_OPTIONS
                              "-Wno-use-after-free;-Wno-maybe-uninitialized;-Wno-array-bounds")
endif()
