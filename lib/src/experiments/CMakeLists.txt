# fusion::experiments: the closed-loop simulator (the rendered world -> fusion::pipeline -> the
# robot's motion), scenarios, their evaluation against the truth, BARN-2D. Namespace fusion::sim.
fusion_add_module(NAME experiments
  SOURCES closed_loop.cpp closed_loop_output.cpp evaluation.cpp scenario.cpp barn.cpp
  PUBLIC_DEPS fusion::sim fusion::pipeline fusion::plan fusion::track fusion::costmap fusion::project fusion::io
  PRIVATE_DEPS TBB::tbb opencv_core opencv_imgproc)
