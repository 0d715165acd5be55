# The Python module coreg (pybind11, Debian's python3-pybind11): built into
# <build>/python/coreg (importable with PYTHONPATH=<build>/python), installed by cmake --install
# into COREG_PYTHON_DIR.
# Debian's interpreter, for which python3-numpy and python3-pytest are installed (another python3
# may come first on PATH).
if(NOT DEFINED PYTHON_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(PYTHON_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "the Python the module is built for")
endif()
find_package(pybind11 2.6 CONFIG REQUIRED)
pybind11_add_module(coreg_python MODULE src/module.cpp src/convert.cpp)
set_target_properties(coreg_python PROPERTIES OUTPUT_NAME _coreg
                      LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/coreg)
target_link_libraries(coreg_python PRIVATE coreg::jobs coreg::registration coreg::calib coreg::io)
coreg_warnings(coreg_python)
# pybind11's headers trip -Wshadow and -Wconversion in places that are theirs.
target_compile_options(coreg_python PRIVATE -Wno-shadow -Wno-conversion)
if(BUILD_SHARED_LIBS)  # the registration's PCL half, opened at run time
  add_dependencies(coreg_python coreg_registration_pcl)
endif()
foreach(f __init__.py _coreg.pyi py.typed)
  configure_file(${CMAKE_CURRENT_SOURCE_DIR}/coreg/${f} ${CMAKE_CURRENT_BINARY_DIR}/coreg/${f} COPYONLY)
endforeach()
set(COREG_PYTHON_DIR "${CMAKE_INSTALL_LIBDIR}/python3/dist-packages" CACHE STRING
    "where cmake --install puts the Python module coreg")
install(TARGETS coreg_python LIBRARY DESTINATION ${COREG_PYTHON_DIR}/coreg)
install(FILES coreg/__init__.py coreg/_coreg.pyi coreg/py.typed DESTINATION ${COREG_PYTHON_DIR}/coreg)
