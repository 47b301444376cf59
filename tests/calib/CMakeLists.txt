# Tests of fusion::calib. calib-detect owns test_calib_detect*; calib-solve appends below.
fusion_add_test(NAME test_calib_detect
  SOURCES test_detect.cpp test_detect_real.cpp
  DEPS fusion::calib fusion::sim ${OpenCV_LIBS})
# The marker renderer's own test (sim/markers.hpp, owned by calib-detect) lives in tests/sim/
# but is registered here, so it does not depend on the state of tests/sim/CMakeLists.txt.
fusion_add_test(NAME test_sim_markers
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/../sim/test_marker_render.cpp
  DEPS fusion::sim fusion::calib ${OpenCV_LIBS})
# ---- calib-solve: add your tests below ----
fusion_add_test(NAME test_calib_solve
  SOURCES test_pnp.cpp test_bundle.cpp test_graph.cpp test_lidar.cpp test_stereo_real.cpp test_export.cpp
  DEPS fusion::calib ${OpenCV_LIBS})
# End-to-end: runs the built fusion-calibrate on a rendered set (needs the sim renderer).
fusion_add_test(NAME test_calib_e2e
  SOURCES test_calibrate_e2e.cpp
  DEPS fusion::calib fusion::sim yaml-cpp ${OpenCV_LIBS})
add_dependencies(test_calib_e2e fusion-calibrate)
