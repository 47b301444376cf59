# fusion_add_module(NAME <m> SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
#   Defines the library target fusion_<m> with the alias fusion::<m>. Headers live in
#   lib/include/fusion/<m>/. A module may only depend on modules earlier in FUSION_MODULES;
#   this is checked here so that a dependency cycle fails at configure time.
function(fusion_add_module)
  cmake_parse_arguments(A "" "NAME" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  set(target fusion_${A_NAME})
  list(FIND FUSION_MODULES ${A_NAME} my_index)
  if(my_index LESS 0)
    message(FATAL_ERROR "module ${A_NAME} is not in FUSION_MODULES")
  endif()
  foreach(dep ${A_PUBLIC_DEPS} ${A_PRIVATE_DEPS})
    if(dep MATCHES "^fusion::(.*)$")
      list(FIND FUSION_MODULES ${CMAKE_MATCH_1} dep_index)
      if(dep_index LESS 0 OR NOT dep_index LESS my_index)
        message(FATAL_ERROR "module ${A_NAME} may not depend on ${dep}: modules depend only downwards (${FUSION_MODULES})")
      endif()
    endif()
  endforeach()
  add_library(${target} ${A_SOURCES})
  add_library(fusion::${A_NAME} ALIAS ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${A_NAME} OUTPUT_NAME fusion_${A_NAME})
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/lib/include> $<INSTALL_INTERFACE:include>
    PRIVATE ${PROJECT_SOURCE_DIR}/lib/src)
  target_link_libraries(${target} PUBLIC ${A_PUBLIC_DEPS} PRIVATE ${A_PRIVATE_DEPS})
  fusion_warnings(${target})
  install(TARGETS ${target} EXPORT fusionTargets ARCHIVE DESTINATION lib LIBRARY DESTINATION lib)
endfunction()

function(fusion_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic)
endfunction()

# fusion_add_app(NAME <tool> SOURCES ... DEPS ...): a command-line tool in bin/.
function(fusion_add_app)
  cmake_parse_arguments(A "" "NAME" "SOURCES;DEPS" ${ARGN})
  add_executable(${A_NAME} ${A_SOURCES})
  target_link_libraries(${A_NAME} PRIVATE ${A_DEPS} CLI11::CLI11)
  target_include_directories(${A_NAME} PRIVATE ${PROJECT_SOURCE_DIR}/apps)
  set_target_properties(${A_NAME} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
  fusion_warnings(${A_NAME})
  install(TARGETS ${A_NAME} RUNTIME DESTINATION bin)
endfunction()

# fusion_add_test(NAME <test> SOURCES ... DEPS ... [LABELS ...]): one GoogleTest binary,
# registered with ctest test by test. Tests find data through FUSION_SOURCE_DIR / FUSION_BINARY_DIR.
function(fusion_add_test)
  cmake_parse_arguments(A "" "NAME;TIMEOUT" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${A_NAME} ${A_SOURCES})
  target_link_libraries(${A_NAME} PRIVATE ${A_DEPS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${A_NAME} PRIVATE
    FUSION_SOURCE_DIR="${PROJECT_SOURCE_DIR}" FUSION_BINARY_DIR="${PROJECT_BINARY_DIR}")
  target_include_directories(${A_NAME} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  fusion_warnings(${A_NAME})
  if(NOT A_TIMEOUT)
    set(A_TIMEOUT 300)
  endif()
  gtest_discover_tests(${A_NAME} DISCOVERY_TIMEOUT 60
    PROPERTIES TIMEOUT ${A_TIMEOUT} LABELS "${A_LABELS}")
endfunction()

# fusion_add_bench(NAME <bench> SOURCES ... DEPS ...): one Google Benchmark binary in bin/.
function(fusion_add_bench)
  cmake_parse_arguments(A "" "NAME" "SOURCES;DEPS" ${ARGN})
  add_executable(${A_NAME} ${A_SOURCES})
  target_link_libraries(${A_NAME} PRIVATE ${A_DEPS} benchmark::benchmark)
  target_compile_definitions(${A_NAME} PRIVATE FUSION_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set_target_properties(${A_NAME} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
  fusion_warnings(${A_NAME})
endfunction()

# fusion_add_module_subdirectories(): adds every subfolder of the current folder that has a
# CMakeLists.txt, skipping folders named after a module that is not in FUSION_ENABLED_MODULES
# and, without the tools (FUSION_BUILD_APPS off), folders not named after a module (e2e tests).
function(fusion_add_module_subdirectories)
  file(GLOB dirs LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
  foreach(d ${dirs})
    get_filename_component(name ${d} NAME)
    list(FIND FUSION_MODULES ${name} is_module)
    list(FIND FUSION_ENABLED_MODULES ${name} is_enabled)
    if(IS_DIRECTORY ${d} AND EXISTS ${d}/CMakeLists.txt AND (is_module LESS 0 OR is_enabled GREATER -1))
      if(is_module LESS 0 AND NOT FUSION_BUILD_APPS)
        continue()
      endif()
      add_subdirectory(${d})
    endif()
  endforeach()
endfunction()
