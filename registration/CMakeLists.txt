# Rejection rules: one file each (src/rejectors/), listed in src/rejection.cpp.
file(GLOB coreg_rejectors CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/rejectors/*.cpp)
coreg_library(registration SOURCES src/pairs.cpp src/rejection.cpp ${coreg_rejectors} src/statistics.cpp src/geometry.cpp
              src/estimation.cpp src/posedness.cpp src/cloud_settings.cpp src/nearest.cpp src/kabsch.cpp src/robust.cpp src/weighted.cpp src/validation.cpp src/compensation.cpp src/result_json.cpp src/uncertainty.cpp
              src/pcl_backend.cpp src/pcl_plugin_loader.cpp src/global.cpp src/consensus.cpp src/spacing.cpp src/determinacy.cpp)
target_link_libraries(coreg_registration PUBLIC coreg::io PRIVATE ${CMAKE_DL_LIBS})
# Where open_module looks when a module is not beside the library that loads it (a static
# build: the library is then part of the executable).
target_compile_definitions(coreg_registration PRIVATE
  COREG_PLUGIN_DIRS="${CMAKE_INSTALL_FULL_LIBDIR}:${CMAKE_CURRENT_BINARY_DIR}")
# The search's pruning bounds and its distances must round alike (nearest.cpp), and the
# bootstrap's sums must be the same bits in its AVX2 clone and the baseline one (uncertainty.cpp):
# no fused multiply-adds, whatever the target CPU.
set_source_files_properties(src/nearest.cpp src/uncertainty.cpp PROPERTIES
                            COMPILE_OPTIONS -ffp-contract=off)

# PCL's estimators, rejectors and cloud registration (src/pcl_backend.hpp): in a shared build a
# module opened on first use, since linked in, libpcl_registration and what it loads cost every
# coreg process about 30 ms of start-up; in a static build part of the library.
set(coreg_pcl_sources src/pcl_estimation.cpp src/cloud.cpp)
set(coreg_pcl_libraries pcl_registration pcl_sample_consensus pcl_search pcl_kdtree pcl_common)
if(BUILD_SHARED_LIBS)
  add_library(coreg_registration_pcl MODULE ${coreg_pcl_sources})
  set_target_properties(coreg_registration_pcl PROPERTIES PREFIX "lib"
                        OUTPUT_NAME coreg_registration_pcl
                        LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  target_link_libraries(coreg_registration_pcl PRIVATE coreg_registration ${coreg_pcl_libraries}
                        ${CMAKE_DL_LIBS})
  target_compile_features(coreg_registration_pcl PRIVATE cxx_std_17)
  coreg_warnings(coreg_registration_pcl)
  install(TARGETS coreg_registration_pcl LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  set(coreg_pcl_target coreg_registration_pcl)
else()
  target_sources(coreg_registration PRIVATE ${coreg_pcl_sources})
  # FLANN's headers, instantiated here, call LZ4 (libpcl_kdtree's dependency).
  target_link_libraries(coreg_registration PRIVATE ${coreg_pcl_libraries} lz4)
  target_compile_definitions(coreg_registration PRIVATE COREG_PCL_LINKED)
  set(coreg_pcl_target coreg_registration)
endif()
target_include_directories(${coreg_pcl_target} SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(${coreg_pcl_target} PRIVATE ${PCL_DEFINITIONS})
# PCL's NDT, GICP and Eigen's SVD, instantiated here, trip GCC 12's flow warnings at -O2
# (false positives inside the library headers).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(src/cloud.cpp PROPERTIES COMPILE_OPTIONS
                              "-Wno-use-after-free;-Wno-maybe-uninitialized;-Wno-array-bounds")
endif()

# PCL's normal estimation, voxel grid and FPFH features, loaded on first use (src/pcl_plugin.hpp;
# its loader is part of the library, which global.cpp and the PCL module both call): linked in,
# libpcl_features alone costs every coreg process about 0.1 s of start-up.
add_library(coreg_pcl_plugin MODULE src/pcl_plugin.cpp)
set_target_properties(coreg_pcl_plugin PROPERTIES PREFIX "lib" OUTPUT_NAME coreg_pcl_plugin
                      LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
# FLANN's headers, instantiated here by the feature search, call LZ4 (libpcl_kdtree's dependency).
target_link_libraries(coreg_pcl_plugin PRIVATE pcl_features pcl_filters pcl_search pcl_kdtree pcl_common lz4)
target_include_directories(coreg_pcl_plugin SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(coreg_pcl_plugin PRIVATE ${PCL_DEFINITIONS})
target_compile_features(coreg_pcl_plugin PRIVATE cxx_std_17)
coreg_warnings(coreg_pcl_plugin)
add_dependencies(coreg_registration coreg_pcl_plugin)
install(TARGETS coreg_pcl_plugin LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
