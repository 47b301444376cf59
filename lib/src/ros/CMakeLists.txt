# fusion::ros: ROS 1 message conversions, bag import/export and the on-robot node's glue.
# Optional: built only when Debian 12's ROS 1 development packages are found (scripts/setup.sh
# installs them). Without them this file defines nothing, and the apps and tests that need
# fusion::ros check `if(TARGET fusion::ros)` and skip themselves; the rest of the build never
# depends on ROS.
#
# How ROS 1 is found on Debian 12: roscpp and the message packages ship pkg-config files that
# work. rosbag_storage does not: its .pc and its catkin CMake config require `pluginlib`, which
# Debian provides only as the ROS 2 (ament) package, so `find_package(rosbag_storage)` fails hard
# and `pkg-config rosbag_storage` reports it missing. rosbag_storage's headers include
# <pluginlib/class_loader.hpp> from that ROS 2 pluginlib, which lives in ROS 2's nested layout
# (/usr/include/<pkg>/<pkg>/), so its include directories are added here by hand.
if(NOT FUSION_BUILD_ROS)
  return()
endif()

pkg_check_modules(FUSION_ROS1 QUIET IMPORTED_TARGET GLOBAL
  roscpp sensor_msgs nav_msgs geometry_msgs tf2_msgs std_msgs tf2 roslz4 console_bridge)
pkg_check_modules(FUSION_TF2_ROS QUIET IMPORTED_TARGET GLOBAL tf2_ros)
find_library(FUSION_ROSBAG_STORAGE_LIBRARY rosbag_storage)
find_path(FUSION_ROSBAG_STORAGE_INCLUDE_DIR rosbag/bag.h)
find_path(FUSION_PLUGINLIB_INCLUDE_DIR pluginlib/class_loader.hpp PATH_SUFFIXES pluginlib)
find_path(FUSION_CLASS_LOADER_INCLUDE_DIR class_loader/class_loader.hpp PATH_SUFFIXES class_loader)
find_path(FUSION_RCUTILS_INCLUDE_DIR rcutils/types.h PATH_SUFFIXES rcutils)
find_path(FUSION_RCPPUTILS_INCLUDE_DIR rcpputils/filesystem_helper.hpp PATH_SUFFIXES rcpputils)
find_path(FUSION_AMENT_INDEX_INCLUDE_DIR ament_index_cpp/get_resource.hpp PATH_SUFFIXES ament_index_cpp)
find_package(Boost QUIET COMPONENTS filesystem)

set(_fusion_ros_missing "")
foreach(v FUSION_ROS1_FOUND FUSION_ROSBAG_STORAGE_LIBRARY FUSION_ROSBAG_STORAGE_INCLUDE_DIR
    FUSION_PLUGINLIB_INCLUDE_DIR FUSION_CLASS_LOADER_INCLUDE_DIR FUSION_RCUTILS_INCLUDE_DIR
    FUSION_RCPPUTILS_INCLUDE_DIR FUSION_AMENT_INDEX_INCLUDE_DIR Boost_FOUND)
  if(NOT ${v})
    list(APPEND _fusion_ros_missing ${v})
  endif()
endforeach()
if(_fusion_ros_missing)
  message(STATUS "fusion: ROS 1 not found (${_fusion_ros_missing}): fusion::ros, fusion-import, "
                 "fusion-export and fusion_node are not built (scripts/setup.sh installs ROS 1)")
  return()
endif()
message(STATUS "fusion: ROS 1 found: building fusion::ros, fusion-import, fusion-export, fusion_node")

# rosbag_storage as an imported target (its include dirs are SYSTEM: no warnings from them).
add_library(fusion_rosbag_storage INTERFACE IMPORTED GLOBAL)
target_include_directories(fusion_rosbag_storage SYSTEM INTERFACE
  ${FUSION_ROSBAG_STORAGE_INCLUDE_DIR} ${FUSION_PLUGINLIB_INCLUDE_DIR}
  ${FUSION_CLASS_LOADER_INCLUDE_DIR} ${FUSION_RCUTILS_INCLUDE_DIR}
  ${FUSION_RCPPUTILS_INCLUDE_DIR} ${FUSION_AMENT_INDEX_INCLUDE_DIR})
target_link_libraries(fusion_rosbag_storage INTERFACE
  ${FUSION_ROSBAG_STORAGE_LIBRARY} PkgConfig::FUSION_ROS1 Boost::filesystem)

fusion_add_module(NAME ros
  SOURCES convert.cpp bag_source.cpp bag_import.cpp bag_records.cpp bag_export.cpp mcap_export.cpp node_params.cpp
  PUBLIC_DEPS fusion::io fusion::rosbag2 fusion::project fusion::costmap fusion::plan fusion::pipeline PkgConfig::FUSION_ROS1 ${OpenCV_LIBS}
  PRIVATE_DEPS fusion_rosbag_storage yaml-cpp)
