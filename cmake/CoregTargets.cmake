# coreg_warnings(target): the warning set for coreg's own code (not for third-party headers,
# which are included as SYSTEM).
function(coreg_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                         -Wno-sign-conversion -Wnon-virtual-dtor -Wold-style-cast)
  if(COREG_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  # GCC's flow analysis sees through the sanitizers' instrumentation poorly and reports
  # uninitialised reads that are not there (its manual says so; std::regex's NFA trips it). The
  # plain build keeps the warning.
  if(COREG_SANITIZE AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(${target} PRIVATE -Wno-maybe-uninitialized)
  endif()
endfunction()

# coreg_library(name SOURCES ...): a library target coreg_<name>, alias coreg::<name>, with its
# public headers in <folder>/include and installed under the export set.
function(coreg_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES" ${ARGN})
  add_library(coreg_${name} ${ARG_SOURCES})
  add_library(coreg::${name} ALIAS coreg_${name})
  set_target_properties(coreg_${name} PROPERTIES EXPORT_NAME ${name} OUTPUT_NAME coreg_${name}
                        VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
  target_include_directories(coreg_${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_features(coreg_${name} PUBLIC cxx_std_17)
  coreg_warnings(coreg_${name})
  install(TARGETS coreg_${name} EXPORT coregTargets
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endfunction()
