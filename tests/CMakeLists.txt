find_package(GTest REQUIRED)
include(GoogleTest)

# A kinematics-free synthetic cell with an exact rigid truth (support/synthetic_cell.hpp).
add_library(coreg_test_cell STATIC support/synthetic_cell.cpp)
target_link_libraries(coreg_test_cell PUBLIC coreg::io Eigen3::Eigen nlohmann_json::nlohmann_json)
target_include_directories(coreg_test_cell PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
coreg_warnings(coreg_test_cell)

function(coreg_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE coreg::registration coreg::io coreg_test_cell GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    COREG_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    COREG_SHARED_DATASETS="${PROJECT_SOURCE_DIR}/../shared/datasets"
    COREG_BINARY="$<TARGET_FILE:coreg>")
  coreg_warnings(${name})
  if(BUILD_SHARED_LIBS)  # the registration's PCL half, opened at run time
    add_dependencies(${name} coreg_registration_pcl)
    target_compile_definitions(${name} PRIVATE COREG_PCL_MODULE)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

coreg_test(test_registration test_registration.cpp)
coreg_test(test_nearest test_nearest.cpp)
coreg_test(test_parallel test_parallel.cpp)
coreg_test(test_robust test_robust.cpp)
target_link_libraries(test_robust PRIVATE Ceres::ceres)
coreg_test(test_global test_global.cpp)
coreg_test(test_determinacy test_determinacy.cpp)
coreg_test(test_paper_cell test_paper_cell.cpp)
coreg_test(test_io test_io.cpp)
target_link_libraries(test_io PRIVATE pcl_io pcl_common)
target_include_directories(test_io SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(test_io PRIVATE ${PCL_DEFINITIONS})
coreg_test(test_cli test_cli.cpp)
add_dependencies(test_cli coreg)
coreg_test(test_ipa test_ipa.cpp)
add_dependencies(test_ipa coreg)

# find_package(coreg) works for a consumer: install, build examples/consumer against it, run it.
# A sanitized coreg takes a sanitized consumer (ASan's runtime must be loaded first, and Eigen
# must allocate as coreg's does), built with the same compiler.
set(consumer_flags "")
if(COREG_SANITIZE OR COREG_FUZZ)
  string(JOIN " " consumer_flags ${coreg_sanitizers} -DEIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()
add_test(NAME install_and_consume
         COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                 -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer -DCXX=${CMAKE_CXX_COMPILER}
                 "-DCXX_FLAGS=${consumer_flags}" -P ${CMAKE_CURRENT_SOURCE_DIR}/install_consumer.cmake)

# Every example in docs/cli.md runs as written.
add_test(NAME docs_examples
         COMMAND bash ${PROJECT_SOURCE_DIR}/docs/examples.sh $<TARGET_FILE:coreg> ${CMAKE_CURRENT_BINARY_DIR}/docs_examples)
coreg_test(test_robot test_robot.cpp)
target_link_libraries(test_robot PRIVATE coreg::robot)
coreg_test(test_grid test_grid.cpp)
target_link_libraries(test_grid PRIVATE coreg::grid)
coreg_test(test_sim test_sim.cpp)
target_link_libraries(test_sim PRIVATE coreg::sim)
coreg_test(test_cell_cli test_cell_cli.cpp)
add_dependencies(test_cell_cli coreg)
coreg_test(test_viz test_viz.cpp)
target_link_libraries(test_viz PRIVATE coreg::viz opencv_core opencv_imgcodecs)
target_include_directories(test_viz SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
coreg_test(test_report_cli test_report_cli.cpp)
add_dependencies(test_report_cli coreg)
target_link_libraries(test_report_cli PRIVATE coreg::jobs opencv_core opencv_imgcodecs)
target_include_directories(test_report_cli SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
coreg_test(test_calib test_calib.cpp)
target_link_libraries(test_calib PRIVATE coreg::calib coreg::sim)
coreg_test(test_register test_register.cpp)
add_dependencies(test_register coreg)
coreg_test(test_compare test_compare.cpp)
add_dependencies(test_compare coreg)
target_link_libraries(test_compare PRIVATE coreg::jobs)
coreg_test(test_malformed test_malformed.cpp)
add_dependencies(test_malformed coreg)
target_link_libraries(test_malformed PRIVATE pcl_io pcl_common)
target_include_directories(test_malformed SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(test_malformed PRIVATE ${PCL_DEFINITIONS})
coreg_test(test_kinematic test_kinematic.cpp)
target_link_libraries(test_kinematic PRIVATE coreg::calib)
add_dependencies(test_kinematic coreg)
coreg_test(test_uncertainty test_uncertainty.cpp)
coreg_test(test_cooperative test_cooperative.cpp)
target_link_libraries(test_cooperative PRIVATE coreg::calib coreg::sim)
add_dependencies(test_cooperative coreg)
coreg_test(test_posedness test_posedness.cpp)
coreg_test(test_refusals test_refusals.cpp)
add_dependencies(test_refusals coreg)
coreg_test(test_outputs test_outputs.cpp)
add_dependencies(test_outputs coreg)
target_link_libraries(test_outputs PRIVATE coreg::jobs)

# The Python module against the command (python/tests, pytest with Debian's interpreter).
if(COREG_BUILD_PYTHON)
  add_test(NAME python_module
           COMMAND ${PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider
                   ${PROJECT_SOURCE_DIR}/python/tests)
  set_tests_properties(python_module PROPERTIES ENVIRONMENT
    "PYTHONPATH=${PROJECT_BINARY_DIR}/python;COREG_BINARY=$<TARGET_FILE:coreg>;COREG_SOURCE_DIR=${PROJECT_SOURCE_DIR};COREG_SHARED_DATASETS=${PROJECT_SOURCE_DIR}/../shared/datasets")
endif()

# The examples run, and print what the paper cell and the truth say.
add_test(NAME example_compensate
         COMMAND $<TARGET_FILE:example_compensate> ${PROJECT_SOURCE_DIR}/datasets)
set_tests_properties(example_compensate PROPERTIES PASS_REGULAR_EXPRESSION
  "T_C t = \\(3\\.4026, 2\\.2938, 2\\.7143\\) mm, r = \\(-0\\.2260, 0\\.0159, 0\\.3003\\) deg\nmean eps 5\\.9046 -> 0\\.4082 mm")
add_test(NAME example_custom_rejector COMMAND $<TARGET_FILE:example_custom_rejector>)
set_tests_properties(example_custom_rejector PROPERTIES PASS_REGULAR_EXPRESSION
  "mad:3.5: converged, 120 of 125 pairs kept\n  rejected 10: .*\n  rejected 40: .*\n  rejected 70: .*\n  rejected 100: .*\n  rejected 120: ")
if(COREG_BUILD_PYTHON)
  add_test(NAME example_tables_py
           COMMAND ${PYTHON_EXECUTABLE} ${PROJECT_SOURCE_DIR}/examples/tables.py
                   ${PROJECT_SOURCE_DIR}/datasets ${CMAKE_CURRENT_BINARY_DIR}/example_maps)
  set_tests_properties(example_tables_py PROPERTIES
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python"
    PASS_REGULAR_EXPRESSION "eps +5\\.9046 +4\\.3691 +8\\.0719 +0\\.7739.*eps' +0\\.4082 +0\\.0363 +0\\.7352 +0\\.1264.*map_eps_3d_after\\.png")
endif()
