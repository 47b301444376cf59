fusion_add_module(NAME plan
  SOURCES grid_view.cpp footprint.cpp kinematics.cpp dwa.cpp global_planner.cpp navigator.cpp options_yaml.cpp costmap_map.cpp prediction.cpp
  PUBLIC_DEPS fusion::core fusion::io fusion::costmap Eigen3::Eigen
  PRIVATE_DEPS opencv_core opencv_imgproc)
