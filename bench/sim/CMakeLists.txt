fusion_add_bench(NAME bench_sim_render
  SOURCES bench_render.cpp
  DEPS fusion::sim TBB::tbb)
fusion_add_bench(NAME bench_sim_closed_loop
  SOURCES bench_closed_loop.cpp
  DEPS fusion::sim)
