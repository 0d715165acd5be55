add_executable(coreg main.cpp common.cpp analyze.cpp compensate.cpp apply.cpp grid.cpp program.cpp simulate.cpp figures.cpp map.cpp report.cpp calibrate.cpp calibrate_kinematics.cpp calibrate_cooperative.cpp register.cpp compare.cpp cloud_options.cpp)
target_link_libraries(coreg PRIVATE coreg::jobs coreg::registration coreg::grid coreg::sim coreg::viz coreg::calib coreg::io CLI11::CLI11)
target_compile_definitions(coreg PRIVATE COREG_VERSION="${PROJECT_VERSION}")
coreg_warnings(coreg)
if(BUILD_SHARED_LIBS)  # the registration's PCL half, opened at run time
  add_dependencies(coreg coreg_registration_pcl)
endif()
# Large blocks in whole huge pages, the executable's malloc for them (large_blocks.cpp). Not a
# library coreg installs: replacing malloc is the program's choice.
add_library(coreg_large_blocks OBJECT large_blocks.cpp)
set_target_properties(coreg_large_blocks PROPERTIES CXX_STANDARD 20)  # constinit
target_compile_options(coreg_large_blocks PRIVATE -fno-builtin)  # no malloc+memset -> calloc
target_link_libraries(coreg_large_blocks PUBLIC ${CMAKE_DL_LIBS})
coreg_warnings(coreg_large_blocks)
target_link_libraries(coreg PRIVATE coreg_large_blocks)
install(TARGETS coreg RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
