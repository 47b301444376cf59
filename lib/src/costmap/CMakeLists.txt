find_package(TBB REQUIRED)
fusion_add_module(NAME costmap
  SOURCES layered_costmap.cpp distance_field.cpp map_output.cpp
  PUBLIC_DEPS fusion::io fusion::project
  PRIVATE_DEPS opencv_imgproc opencv_imgcodecs TBB::tbb)
# The camera points' loop is branch-free with selects and min/max of floats; GCC vectorises it
# only when float compares may not trap (no numerical result changes: nothing enables FP traps).
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(layered_costmap.cpp PROPERTIES COMPILE_OPTIONS "-fno-trapping-math;-ffp-contract=off")
endif()
