# fusion::rosbag2 on its own (MCAP, CDR, ros2msg), and the tools against independent readers and
# writers from npm (tests/rosbag2/node, installed by scripts/setup.sh with `npm ci`).
fusion_add_test(NAME test_rosbag2
  SOURCES test_rosbag2.cpp
  DEPS fusion::rosbag2
  TIMEOUT 60)
if(TARGET fusion::ros AND TARGET fusion-import AND TARGET fusion-export)
  find_program(FUSION_NODE node)
  if(NOT FUSION_NODE)
    message(STATUS "fusion: node not found: test_rosbag2_tools is not built (scripts/setup.sh installs Node.js)")
    return()
  endif()
  fusion_add_test(NAME test_rosbag2_tools
    SOURCES test_rosbag2_tools.cpp
    DEPS fusion::ros fusion_rosbag_storage ${OpenCV_LIBS}
    TIMEOUT 120)
  target_compile_definitions(test_rosbag2_tools PRIVATE FUSION_NODE="${FUSION_NODE}")
  add_dependencies(test_rosbag2_tools fusion-import fusion-export)
endif()
