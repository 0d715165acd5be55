cmake_minimum_required(VERSION 3.20)
# C is enabled because Debian's VTK config (pulled in by PCL) needs MPI's C bindings.
project(coreg VERSION 0.1.0 DESCRIPTION "Accuracy analysis and compensation for cooperating robots"
        LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(BUILD_SHARED_LIBS "Build coreg's libraries as shared libraries" ON)
option(COREG_WERROR "Treat warnings in coreg's own targets as errors" ON)
option(COREG_BUILD_TESTS "Build the tests" ON)
option(COREG_BUILD_BENCH "Build the benchmarks (with the tests)" ON)
# Sanitizer builds (scripts/run-sanitized-tests.sh, scripts/run-fuzz.sh): every coreg target,
# tests included, with AddressSanitizer and UndefinedBehaviorSanitizer, any finding fatal.
option(COREG_SANITIZE "Build with -fsanitize=address,undefined" OFF)
# libFuzzer targets in fuzz/ (clang only); implies the sanitizers and coverage instrumentation.
option(COREG_FUZZ "Build the libFuzzer targets in fuzz/ (clang)" OFF)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(CoregTargets)

# Installed binaries find coreg's shared libraries next to them.
set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")

if(COREG_SANITIZE OR COREG_FUZZ)
  set(coreg_sanitizers -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  if(COREG_FUZZ)
    if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
      message(FATAL_ERROR "COREG_FUZZ needs clang (CXX=clang++), found ${CMAKE_CXX_COMPILER_ID}")
    endif()
    list(APPEND coreg_sanitizers -fsanitize=fuzzer-no-link)
  endif()
  add_compile_options(${coreg_sanitizers})
  add_link_options(-fsanitize=address,undefined)
  # Eigen stops trusting glibc's 16-byte aligned malloc when it sees __SANITIZE_ADDRESS__ and
  # switches to its own offset allocator; Debian's PCL (built without ASan) allocates with plain
  # malloc, so an Eigen buffer allocated in PCL and freed in coreg (or the other way round) would
  # be a heap-buffer-overflow. Keep coreg's Eigen on PCL's allocator.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 2 REQUIRED)
find_package(PCL 1.12 REQUIRED COMPONENTS common io kdtree search sample_consensus registration)
# Debian's PCL is built as C++14, where Eigen gives PCL's classes (PointCloud among them) an
# operator new and delete of their own (malloc, free); as C++17 Eigen leaves them out. Template
# code that PCL and coreg both instantiate is one function at run time (the deleter of a
# shared_ptr to a PointCloud that PCL allocated is coreg's), so coreg's code that includes PCL is
# compiled as PCL's was.
list(APPEND PCL_DEFINITIONS -DEIGEN_HAS_CXX17_OVERALIGN=0)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs freetype)
# PNG files are written with libpng itself: OpenCV's imgcodecs would load about 140 shared
# libraries (GDAL, HEIF, DICOM, ...) into every coreg run, 0.1 s and 40 MB before main().
find_package(PNG REQUIRED)
# Levenberg-Marquardt of the kinematic calibration (calib/src/kinematic.cpp).
find_package(Ceres 2 REQUIRED)

add_subdirectory(core)
add_subdirectory(io)
add_subdirectory(registration)
add_subdirectory(robot)
add_subdirectory(grid)
add_subdirectory(sim)
add_subdirectory(viz)
add_subdirectory(calib)
add_subdirectory(jobs)
add_subdirectory(tools)
# The Python module: shared builds without sanitizers (a sanitized module would need the
# sanitizer runtime preloaded into the interpreter).
if(BUILD_SHARED_LIBS AND NOT COREG_SANITIZE AND NOT COREG_FUZZ)
  option(COREG_BUILD_PYTHON "Build the Python module coreg (python/)" ON)
else()
  set(COREG_BUILD_PYTHON OFF)
endif()
if(COREG_BUILD_PYTHON)
  add_subdirectory(python)
endif()

if(COREG_BUILD_TESTS)
  enable_testing()
  add_subdirectory(examples)
  add_subdirectory(tests)
  if(COREG_BUILD_BENCH)
    add_subdirectory(bench)
  endif()
endif()
if(COREG_FUZZ)
  add_subdirectory(fuzz)
endif()

# ---- install and package config ------------------------------------------------------------
install(EXPORT coregTargets NAMESPACE coreg:: FILE coregTargets.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/coreg)
configure_package_config_file(cmake/coregConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/coregConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/coreg)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/coregConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/coregConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/coregConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/coreg)
