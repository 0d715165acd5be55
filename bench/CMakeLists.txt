# Benchmarks: built with the tests (so that they keep compiling), run by bench/run.sh only.
add_executable(register_vs_pcl register_vs_pcl.cpp)
target_link_libraries(register_vs_pcl PRIVATE coreg::registration coreg::io pcl_io pcl_registration pcl_filters pcl_kdtree pcl_search pcl_common)
target_include_directories(register_vs_pcl SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(register_vs_pcl PRIVATE ${PCL_DEFINITIONS})
coreg_warnings(register_vs_pcl)
# Eigen's float Umeyama, instantiated by PCL's ICP here, trips GCC 12's bounds warning at -O2.
target_compile_options(register_vs_pcl PRIVATE -Wno-array-bounds)
add_executable(paired_and_text paired_and_text.cpp)
target_link_libraries(paired_and_text PRIVATE coreg::registration coreg::io pcl_io pcl_registration pcl_common)
target_include_directories(paired_and_text SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(paired_and_text PRIVATE ${PCL_DEFINITIONS})
coreg_warnings(paired_and_text)
target_compile_options(paired_and_text PRIVATE -Wno-array-bounds)
if(BUILD_SHARED_LIBS)  # the registration's PCL half, opened at run time
  add_dependencies(register_vs_pcl coreg_registration_pcl)
  add_dependencies(paired_and_text coreg_registration_pcl)
endif()
