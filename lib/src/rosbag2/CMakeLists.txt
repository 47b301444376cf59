# fusion::rosbag2: ROS 2 bags without ROS: the MCAP container (zstd / lz4 chunks), CDR, the
# ros2msg definitions of the types the toolkit exchanges, rosbag2's SQLite storage. Debian 12
# packages no MCAP library: the container is written here over libzstd, liblz4 and libsqlite3
# (scripts/setup.sh installs their -dev packages); CRC-32 comes from libdeflate, which io uses.
fusion_add_module(NAME rosbag2
  SOURCES mcap_reader.cpp mcap_writer.cpp cdr.cpp ros2msg.cpp bag.cpp
  PUBLIC_DEPS fusion::io)
pkg_check_modules(FUSION_ROSBAG2_DEPS REQUIRED libzstd liblz4 sqlite3 libdeflate)
target_include_directories(fusion_rosbag2 PRIVATE ${FUSION_ROSBAG2_DEPS_INCLUDE_DIRS})
target_link_libraries(fusion_rosbag2 PRIVATE ${FUSION_ROSBAG2_DEPS_LINK_LIBRARIES})
