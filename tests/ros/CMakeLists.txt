# Tests of fusion::ros and its tools; only when ROS 1 was found (lib/src/ros/CMakeLists.txt).
if(NOT TARGET fusion::ros)
  return()
endif()
fusion_add_test(NAME test_ros_bag
  SOURCES test_ros_bag.cpp
  DEPS fusion::ros fusion_rosbag_storage ${OpenCV_LIBS}
  TIMEOUT 120)
add_dependencies(test_ros_bag fusion-import fusion-export)
fusion_add_test(NAME test_ros_params
  SOURCES test_ros_params.cpp
  DEPS fusion::ros)
# Bags in drivers' layouts from real scans and frames, through import, project, plan, export.
fusion_add_test(NAME test_ros_layouts
  SOURCES test_ros_layouts.cpp
  DEPS fusion::ros fusion_rosbag_storage ${OpenCV_LIBS} opencv_calib3d yaml-cpp
  TIMEOUT 300)
add_dependencies(test_ros_layouts fusion-import fusion-export fusion-project fusion-plan)
# End to end with a real rosmaster (ros-core) on a free loopback port and the real fusion_node.
if(TARGET fusion_node)
  find_program(FUSION_ROSMASTER rosmaster)
  if(FUSION_ROSMASTER)
    fusion_add_test(NAME test_ros_node
      SOURCES test_ros_node.cpp
      DEPS fusion::ros fusion::sim PkgConfig::FUSION_ROS1 ${OpenCV_LIBS}
      TIMEOUT 120 LABELS ros)
    add_dependencies(test_ros_node fusion_node)
  endif()
endif()
