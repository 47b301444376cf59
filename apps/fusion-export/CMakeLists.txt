# Built only with ROS 1 (lib/src/ros/CMakeLists.txt defines fusion::ros when it is found).
if(TARGET fusion::ros)
  fusion_add_app(NAME fusion-export SOURCES main.cpp DEPS fusion::ros)
endif()
