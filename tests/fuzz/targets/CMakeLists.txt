# libFuzzer targets of the readers (FUSION_FUZZ=ON with clang; how to run them: tests/fuzz/README.md).
# The libraries they link are instrumented too (-fsanitize=fuzzer-no-link, top-level CMakeLists).
function(fusion_add_fuzzer name)
  cmake_parse_arguments(A "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${A_SOURCES})
  target_link_libraries(${name} PRIVATE ${A_DEPS})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/lib/src)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
endfunction()

fusion_add_fuzzer(fuzz_streams SOURCES fuzz_streams.cpp DEPS fusion::io)
fusion_add_fuzzer(fuzz_rig_yaml SOURCES fuzz_rig_yaml.cpp DEPS fusion::io)
fusion_add_fuzzer(fuzz_target_yaml SOURCES fuzz_target_yaml.cpp DEPS fusion::io)
fusion_add_fuzzer(fuzz_map SOURCES fuzz_map.cpp DEPS fusion::io)
fusion_add_fuzzer(fuzz_png SOURCES fuzz_png.cpp DEPS fusion::io)
# The bag record walker is byte code of its own: built from its source, without ROS.
fusion_add_fuzzer(fuzz_bag_records SOURCES fuzz_bag_records.cpp ${PROJECT_SOURCE_DIR}/lib/src/ros/bag_records.cpp
                  DEPS fusion::core)
