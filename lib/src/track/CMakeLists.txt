# fusion::track: people (moving obstacles) from 2D points: detection, data association, a
# constant-velocity Kalman filter per track. figure.cpp is the module's only OpenCV file.
fusion_add_module(NAME track
  SOURCES detect.cpp assignment.cpp tracker.cpp records.cpp figure.cpp options_yaml.cpp
  PUBLIC_DEPS fusion::core fusion::io Eigen3::Eigen opencv_core
  PRIVATE_DEPS opencv_imgproc)
