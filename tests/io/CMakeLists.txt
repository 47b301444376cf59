fusion_add_test(NAME test_io SOURCES test_streams.cpp test_rig.cpp test_map.cpp test_misc.cpp test_mistakes.cpp
  DEPS fusion::io opencv_imgcodecs)

# The PNG fast path against OpenCV's decoder; libdeflate's compressor writes the test PNGs.
fusion_add_test(NAME test_io_images SOURCES test_images.cpp DEPS fusion::io opencv_imgcodecs ${LIBDEFLATE_LINK_LIBRARIES})
target_include_directories(test_io_images PRIVATE ${LIBDEFLATE_INCLUDE_DIRS})
