fusion_add_bench(NAME bench_track SOURCES bench_track.cpp DEPS fusion::track)
