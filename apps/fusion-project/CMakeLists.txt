# fusion-project: depth cameras onto the LiDAR scan plane (issue 5). The costmap output of
# issue 6 lives in costmap_output.{hpp,cpp} (owned by the costmap module) and is compiled in
# when present.
set(fusion_project_sources main.cpp)
set(fusion_project_deps fusion::project Threads::Threads)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/costmap_output.cpp AND TARGET fusion_costmap)
  list(APPEND fusion_project_sources costmap_output.cpp)
  list(APPEND fusion_project_deps fusion::costmap)
endif()
fusion_add_app(NAME fusion-project SOURCES ${fusion_project_sources} DEPS ${fusion_project_deps})
