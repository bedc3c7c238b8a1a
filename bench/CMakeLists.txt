# Benchmarks (not tests): build/plain/bench/bench_correction; see README "Performance".
add_executable(bench_correction bench_correction.cpp)
target_link_libraries(bench_correction PRIVATE emtc::emtc benchmark::benchmark)
target_compile_options(bench_correction PRIVATE ${EMTC_WARNINGS})
