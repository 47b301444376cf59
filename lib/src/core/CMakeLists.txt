fusion_add_module(NAME core
  SOURCES error.cpp types.cpp frames.cpp time.cpp camera.cpp progress.cpp
  PUBLIC_DEPS Eigen3::Eigen)
