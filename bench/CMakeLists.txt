# One folder per module benchmarked; each has its own CMakeLists.txt.
file(GLOB app_dirs LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(d ${app_dirs})
  get_filename_component(name ${d} NAME)
  list(FIND FUSION_MODULES ${name} is_module)
  list(FIND FUSION_ENABLED_MODULES ${name} is_enabled)
  if(IS_DIRECTORY ${d} AND EXISTS ${d}/CMakeLists.txt AND (is_module LESS 0 OR is_enabled GREATER -1))
    if(is_module LESS 0 AND NOT FUSION_BUILD_APPS)
      continue()  # end-to-end tests need the tools
    endif()
    add_subdirectory(${d})
  endif()
endforeach()
