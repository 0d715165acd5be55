# libFuzzer targets, one per reader (COREG_FUZZ=ON, clang; scripts/run-fuzz.sh builds and runs
# them). The root CMakeLists adds the sanitizers and -fsanitize=fuzzer-no-link to every target;
# these link libFuzzer's main. Seed corpora: tests/fuzz-corpus/<target>/; dictionaries: fuzz/*.dict
# (coreg_fuzz_dict_<target> below).
set(coreg_fuzz_targets fuzz_points_text fuzz_pcd fuzz_ply fuzz_poses fuzz_transform fuzz_robot
                       fuzz_cell fuzz_plan)
foreach(target IN LISTS coreg_fuzz_targets)
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE coreg::io coreg::robot coreg::grid)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  coreg_warnings(${target})
endforeach()
set_target_properties(${coreg_fuzz_targets} PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                                                       ${CMAKE_CURRENT_BINARY_DIR})

# libFuzzer dictionaries (-dict=): header keywords of the format each target reads.
set(coreg_fuzz_dict_fuzz_points_text text.dict)
set(coreg_fuzz_dict_fuzz_poses text.dict)
set(coreg_fuzz_dict_fuzz_plan text.dict)
set(coreg_fuzz_dict_fuzz_pcd pcd.dict)
set(coreg_fuzz_dict_fuzz_ply ply.dict)
set(coreg_fuzz_dict_fuzz_transform transform.dict)
set(coreg_fuzz_dict_fuzz_robot json.dict)
set(coreg_fuzz_dict_fuzz_cell json.dict)

# `cmake --build . --target coreg_fuzz` builds all of them; targets.txt lists, one line per
# target, its name, its binary and its dictionary ("-" for none), for scripts/run-fuzz.sh.
add_custom_target(coreg_fuzz DEPENDS ${coreg_fuzz_targets})
set(coreg_fuzz_list "")
foreach(target IN LISTS coreg_fuzz_targets)
  set(dict -)
  if(DEFINED coreg_fuzz_dict_${target})
    set(dict ${CMAKE_CURRENT_SOURCE_DIR}/${coreg_fuzz_dict_${target}})
  endif()
  string(APPEND coreg_fuzz_list "${target}\t$<TARGET_FILE:${target}>\t${dict}\n")
endforeach()
file(GENERATE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/targets.txt CONTENT "${coreg_fuzz_list}")
