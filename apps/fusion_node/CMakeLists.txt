# Built only with ROS 1 (lib/src/ros/CMakeLists.txt defines fusion::ros when it is found) and tf2_ros.
if(TARGET fusion::ros AND TARGET PkgConfig::FUSION_TF2_ROS)
  fusion_add_app(NAME fusion_node SOURCES main.cpp DEPS fusion::ros fusion::track PkgConfig::FUSION_TF2_ROS)
endif()
