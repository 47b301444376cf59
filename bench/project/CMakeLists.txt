# pcl_baseline.cpp is compiled into this benchmark and into tests/project/test_project_pcl (which
# checks both agree); the benchmark frame comes from the tests' analytic scene renderer.
fusion_add_bench(NAME bench_project
  SOURCES bench_project.cpp pcl_baseline.cpp ${PROJECT_SOURCE_DIR}/tests/project/analytic_scene.cpp
  DEPS fusion::project PkgConfig::PCL)
target_include_directories(bench_project PRIVATE ${PROJECT_SOURCE_DIR}/tests/project)

# Input of throughput.sh: a 60 s log written with the sim module's log writer.
fusion_add_bench(NAME make_sim_log SOURCES make_sim_log.cpp DEPS fusion::sim)

# Rewrites PNGs at another zlib level (what the payloads' level costs the tool).
fusion_add_bench(NAME png_level SOURCES png_level.cpp DEPS fusion::io)
