fusion_add_test(NAME test_io SOURCES test_streams.cpp test_rig.cpp test_map.cpp test_misc.cpp
  DEPS fusion::io opencv_imgcodecs)
