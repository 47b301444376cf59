fusion_add_bench(NAME bench_sim_closed_loop
  SOURCES bench_closed_loop.cpp
  DEPS fusion::experiments)
