fusion_add_module(NAME io
  SOURCES yaml.cpp atomic.cpp cli.cpp rig.cpp streams.cpp images.cpp images_png.cpp map.cpp target.cpp log.cpp log_check.cpp rig_check.cpp plot.cpp calibration.cpp
  PUBLIC_DEPS fusion::core yaml-cpp opencv_core
  PRIVATE_DEPS opencv_imgcodecs opencv_imgproc)
# libdeflate (Debian 12: libdeflate-dev) inflates the PNG payloads on images_png.cpp's fast path.
pkg_check_modules(LIBDEFLATE REQUIRED libdeflate)
target_include_directories(fusion_io PRIVATE ${LIBDEFLATE_INCLUDE_DIRS})
target_link_libraries(fusion_io PRIVATE ${LIBDEFLATE_LINK_LIBRARIES})
# PCL stays in this one translation unit (its headers compile slowly).
add_library(fusion_io_pcd OBJECT pcd.cpp)
target_include_directories(fusion_io_pcd PRIVATE ${PROJECT_SOURCE_DIR}/lib/include)
target_link_libraries(fusion_io_pcd PRIVATE Eigen3::Eigen PkgConfig::PCL)
fusion_warnings(fusion_io_pcd)
target_sources(fusion_io PRIVATE $<TARGET_OBJECTS:fusion_io_pcd>)
target_link_libraries(fusion_io PRIVATE PkgConfig::PCL)
