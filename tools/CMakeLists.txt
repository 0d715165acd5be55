add_executable(coreg main.cpp common.cpp analyze.cpp compensate.cpp apply.cpp grid.cpp program.cpp simulate.cpp figures.cpp map.cpp report.cpp calibrate.cpp calibrate_kinematics.cpp calibrate_cooperative.cpp register.cpp compare.cpp cloud_options.cpp)
target_link_libraries(coreg PRIVATE coreg::jobs coreg::registration coreg::grid coreg::sim coreg::viz coreg::calib coreg::io CLI11::CLI11)
target_compile_definitions(coreg PRIVATE COREG_VERSION="${PROJECT_VERSION}")
coreg_warnings(coreg)
if(BUILD_SHARED_LIBS)  # the registration's PCL half, opened at run time
  add_dependencies(coreg coreg_registration_pcl)
endif()
install(TARGETS coreg RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
