# Tests of fusion::ros and its tools; only when ROS 1 was found (lib/src/ros/CMakeLists.txt).
if(NOT TARGET fusion::ros)
  return()
endif()
fusion_add_test(NAME test_ros_bag
  SOURCES test_ros_bag.cpp
  DEPS fusion::ros fusion_rosbag_storage ${OpenCV_LIBS}
  TIMEOUT 120)
add_dependencies(test_ros_bag fusion-import fusion-export)
