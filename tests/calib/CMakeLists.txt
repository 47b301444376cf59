# Tests of fusion::calib. calib-detect owns test_calib_detect*; calib-solve appends below.
fusion_add_test(NAME test_calib_detect
  SOURCES test_detect.cpp test_detect_real.cpp
  DEPS fusion::calib fusion::sim ${OpenCV_LIBS})
# ---- calib-solve: add your tests below ----
fusion_add_test(NAME test_calib_solve
  SOURCES test_pnp.cpp test_bundle.cpp
  DEPS fusion::calib ${OpenCV_LIBS})
