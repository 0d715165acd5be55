# Every job the command line does, as one library call whose result writes the same JSON the
# command writes (the command line only parses flags, names files and maps errors to exit codes).
coreg_library(jobs SOURCES src/messages.cpp src/parameters.cpp src/apply.cpp src/text.cpp src/compensate.cpp src/register.cpp src/kinematics.cpp src/maps.cpp src/compare.cpp src/simulate.cpp src/analyze.cpp src/calibrate.cpp src/cooperative.cpp src/report.cpp)
target_link_libraries(coreg_jobs PUBLIC coreg::registration coreg::calib coreg::grid coreg::sim coreg::viz coreg::io
                      nlohmann_json::nlohmann_json)
target_compile_definitions(coreg_jobs PRIVATE COREG_VERSION="${PROJECT_VERSION}")
