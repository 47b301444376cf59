cmake_minimum_required(VERSION 3.22)
project(fusion VERSION 0.1.0 LANGUAGES CXX)

# Multisensor fusion toolkit: calibration, depth-to-scan projection, multilayer costmap, DWA.
# Modules, in dependency order (a module may depend only on those before it):
#   core -> io -> rosbag2 -> calib -> project -> costmap -> track -> plan -> pipeline -> sim -> experiments -> ros
#   (ros: only when roscpp is found)
set(FUSION_MODULES core io rosbag2 calib project costmap track plan pipeline sim experiments ros)

# Developers may build a subset while other modules are in progress, e.g.
#   -DFUSION_BUILD_MODULES="core;io" -DFUSION_BUILD_APPS=OFF
# Empty (the default) means all: a build tree configured before a module was added gets it too.
set(FUSION_BUILD_MODULES "" CACHE STRING "modules to build (default, empty: all)")
if(FUSION_BUILD_MODULES)
  set(FUSION_ENABLED_MODULES ${FUSION_BUILD_MODULES})
else()
  set(FUSION_ENABLED_MODULES ${FUSION_MODULES})
endif()
option(FUSION_BUILD_APPS "Build the command-line tools" ON)
option(FUSION_BUILD_TESTS "Build the GoogleTest suite" ON)
option(FUSION_BUILD_BENCH "Build the Google Benchmark binaries" ON)
option(FUSION_BUILD_ROS "Build the ROS 1 tools (fusion-import/export, fusion_node) when roscpp is found" ON)
# Hostile-input checking (issue 20; tests/fuzz/README.md): an AddressSanitizer + UBSan build
# of everything (scripts/sanitize.sh), and the readers' libFuzzer targets (clang).
option(FUSION_SANITIZE "Build with AddressSanitizer and UBSan (scripts/sanitize.sh)" OFF)
option(FUSION_FUZZ "Build the readers' libFuzzer targets in fuzz/ (clang; implies the sanitizers)" OFF)
if(FUSION_SANITIZE OR FUSION_FUZZ)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(FUSION_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "FUSION_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
find_program(FUSION_CCACHE ccache)
if(FUSION_CCACHE)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${FUSION_CCACHE})
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(FusionHelpers)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d aruco)
find_package(Ceres REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(APRILTAG REQUIRED IMPORTED_TARGET apriltag)
# PCL through pkg-config: Debian's PCLConfig.cmake drags in VTK, whose CMake config requires MPI
# development files. PkgConfig::PCL is used only by io's PCD translation unit and the benchmark
# baseline (PCL headers compile slowly: keep them there).
pkg_check_modules(PCL REQUIRED IMPORTED_TARGET pcl_common pcl_io pcl_filters)

foreach(m ${FUSION_ENABLED_MODULES})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/lib/src/${m}/CMakeLists.txt)
    add_subdirectory(lib/src/${m})
  endif()
endforeach()

if(FUSION_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(FUSION_FUZZ)
  add_subdirectory(tests/fuzz/targets)
endif()

if(FUSION_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(FUSION_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

# Installed package config so a robot workspace can find_package(fusion).
include(CMakePackageConfigHelpers)
install(DIRECTORY lib/include/ DESTINATION include)
install(EXPORT fusionTargets NAMESPACE fusion:: DESTINATION lib/cmake/fusion)
configure_package_config_file(cmake/fusionConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/fusionConfig.cmake INSTALL_DESTINATION lib/cmake/fusion)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/fusionConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/fusionConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/fusionConfigVersion.cmake DESTINATION lib/cmake/fusion)
