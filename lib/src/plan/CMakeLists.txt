fusion_add_module(NAME plan
  SOURCES grid_view.cpp footprint.cpp kinematics.cpp dwa.cpp global_planner.cpp navigator.cpp options_yaml.cpp
  PUBLIC_DEPS fusion::core fusion::io Eigen3::Eigen
  PRIVATE_DEPS opencv_core opencv_imgproc)
