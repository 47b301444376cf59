fusion_add_bench(NAME bench_plan SOURCES bench_plan.cpp naive_dwa.cpp DEPS fusion::plan)
