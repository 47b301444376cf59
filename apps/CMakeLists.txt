# One folder per command-line tool; each has its own CMakeLists.txt.
# FUSION_ENABLED_APPS (default: all) lets a developer configure a subset while others are in progress.
set(FUSION_ENABLED_APPS "all" CACHE STRING "tools to build: 'all' or a list of folder names")
file(GLOB app_dirs LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(d ${app_dirs})
  get_filename_component(name ${d} NAME)
  list(FIND FUSION_ENABLED_APPS ${name} enabled)
  if(IS_DIRECTORY ${d} AND EXISTS ${d}/CMakeLists.txt AND (FUSION_ENABLED_APPS STREQUAL "all" OR enabled GREATER -1))
    add_subdirectory(${d})
  endif()
endforeach()
