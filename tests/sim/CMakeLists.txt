# Sensor rendering (sim): worlds, ray casting, depth / scan / odometry / pose, log writer.
# (Registered only once their sources are committed.)
foreach(t world:test_world.cpp render:test_render.cpp log:test_log_writer.cpp)
  string(REPLACE ":" ";" t ${t})
  list(GET t 0 name)
  list(GET t 1 src)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${src})
    fusion_add_test(NAME test_sim_${name} SOURCES ${src} DEPS fusion::sim)
  endif()
endforeach()

# closed loop (simloop): closed-loop simulator, fusion-sim and BARN-2D regression tests (issue 8).
fusion_add_test(NAME test_sim_closed_loop SOURCES test_closed_loop.cpp DEPS fusion::sim)
fusion_add_test(NAME test_sim_barn SOURCES test_barn.cpp DEPS fusion::sim)
# fusion-sim's closed-loop command line (both forms of the contract).
if(FUSION_BUILD_APPS)
  fusion_add_test(NAME test_sim_cli SOURCES test_fusion_sim_cli.cpp DEPS fusion::core)
  add_dependencies(test_sim_cli fusion-sim)
endif()
