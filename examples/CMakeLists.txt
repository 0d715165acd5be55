# The examples, built in the tree and run by the tests (tests/CMakeLists.txt). consumer/ is built
# apart, against an installed coreg (tests/install_consumer.cmake).
add_executable(example_compensate compensate.cpp)
target_link_libraries(example_compensate PRIVATE coreg::jobs)
add_executable(example_custom_rejector custom_rejector.cpp)
target_link_libraries(example_custom_rejector PRIVATE coreg::registration)
foreach(e example_compensate example_custom_rejector)
  coreg_warnings(${e})
  if(BUILD_SHARED_LIBS)
    add_dependencies(${e} coreg_registration_pcl)
  endif()
endforeach()
