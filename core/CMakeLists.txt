# What every module shares and nothing here reads or writes: errors by exit code, pose forms,
# the point set and its ids, memory hints, the warning and progress sinks.
coreg_library(core SOURCES src/pose.cpp src/id_index.cpp src/memory.cpp src/warnings.cpp src/progress.cpp src/morton.cpp)
target_link_libraries(coreg_core PUBLIC Eigen3::Eigen)
