coreg_library(registration SOURCES src/pairs.cpp src/statistics.cpp src/geometry.cpp
              src/estimation.cpp src/cloud.cpp src/nearest.cpp src/kabsch.cpp src/validation.cpp src/compensation.cpp src/result_json.cpp src/uncertainty.cpp
              src/pcl_plugin_loader.cpp)
target_link_libraries(coreg_registration PUBLIC coreg::io PRIVATE pcl_registration pcl_sample_consensus pcl_search pcl_kdtree pcl_common ${CMAKE_DL_LIBS})

# PCL's normal estimation and voxel grid, loaded on first use (src/pcl_plugin.hpp): linked in,
# libpcl_features alone costs every coreg process about 0.1 s of start-up.
add_library(coreg_pcl_plugin MODULE src/pcl_plugin.cpp)
set_target_properties(coreg_pcl_plugin PROPERTIES PREFIX "lib" OUTPUT_NAME coreg_pcl_plugin
                      LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(coreg_pcl_plugin PRIVATE pcl_features pcl_filters pcl_search pcl_kdtree pcl_common)
target_include_directories(coreg_pcl_plugin SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(coreg_pcl_plugin PRIVATE ${PCL_DEFINITIONS})
target_compile_features(coreg_pcl_plugin PRIVATE cxx_std_17)
coreg_warnings(coreg_pcl_plugin)
add_dependencies(coreg_registration coreg_pcl_plugin)
# Where the loader looks when the plugin is not beside the library that loads it (a static
# build: the library is then part of the executable).
target_compile_definitions(coreg_registration PRIVATE
  COREG_PLUGIN_DIRS="${CMAKE_INSTALL_FULL_LIBDIR}:$<TARGET_FILE_DIR:coreg_pcl_plugin>")
install(TARGETS coreg_pcl_plugin LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
target_include_directories(coreg_registration SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(coreg_registration PRIVATE ${PCL_DEFINITIONS})
# The search's pruning bounds and its distances must round alike (nearest.cpp): no fused
# multiply-adds, whatever the target CPU.
set_source_files_properties(src/nearest.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
# PCL's NDT, GICP and Eigen's SVD, instantiated here, trip GCC 12's flow warnings at -O2
# (false positives inside the library headers).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(src/cloud.cpp PROPERTIES COMPILE_OPTIONS
                              "-Wno-use-after-free;-Wno-maybe-uninitialized;-Wno-array-bounds")
endif()
