add_library(fusion_test_project_scene STATIC analytic_scene.cpp)
target_link_libraries(fusion_test_project_scene PUBLIC fusion::io)
target_include_directories(fusion_test_project_scene PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
fusion_warnings(fusion_test_project_scene)

# The tests' scalar AccumulateDepthFrame, which every kernel must equal bit for bit: the float
# operations of the contract and nothing fused (no FMA contraction).
set_source_files_properties(scalar_reference.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")

fusion_add_test(NAME test_project_projection SOURCES test_projection.cpp scalar_reference.cpp
  DEPS fusion::project fusion_test_project_scene)

fusion_add_test(NAME test_project_tool SOURCES test_tool.cpp DEPS fusion::io fusion::pipeline fusion_test_project_scene)
add_dependencies(test_project_tool fusion-project)

# The PCL baseline of the benchmark, compiled in here too: both must give the same beams.
fusion_add_test(NAME test_project_pcl
  SOURCES test_pcl_agreement.cpp ${PROJECT_SOURCE_DIR}/bench/project/pcl_baseline.cpp
  DEPS fusion::project fusion_test_project_scene PkgConfig::PCL)
target_include_directories(test_project_pcl PRIVATE ${PROJECT_SOURCE_DIR}/bench/project)

fusion_add_test(NAME test_project_real
  SOURCES test_real_depth.cpp scalar_reference.cpp ${PROJECT_SOURCE_DIR}/bench/project/pcl_baseline.cpp
  DEPS fusion::project fusion_test_project_scene PkgConfig::PCL opencv_imgcodecs)
target_include_directories(test_project_real PRIVATE ${PROJECT_SOURCE_DIR}/bench/project)

# Frames rendered by the sim module (tests may use any module).
if(TARGET fusion_sim)
  fusion_add_test(NAME test_project_sim SOURCES test_sim_render.cpp
    DEPS fusion::project fusion::sim fusion_test_project_scene)
endif()
