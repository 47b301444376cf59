fusion_add_bench(NAME bench_sim_render
  SOURCES bench_render.cpp
  DEPS fusion::sim TBB::tbb)
