# Benchmarks (not tests): build/plain/bench/bench_correction; see README "Performance".
add_executable(bench_correction bench_correction.cpp)
target_link_libraries(bench_correction PRIVATE emtc::emtc emtc::fitting benchmark::benchmark)
target_compile_options(bench_correction PRIVATE ${EMTC_WARNINGS})
add_executable(bench_self_calibration bench_self_calibration.cpp)
target_link_libraries(bench_self_calibration PRIVATE emtc::emtc emtc::fitting benchmark::benchmark)
target_compile_options(bench_self_calibration PRIVATE ${EMTC_WARNINGS})
