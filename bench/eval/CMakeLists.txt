add_executable(bench_eval bench_eval.cc)
target_link_libraries(bench_eval PRIVATE cnnslam_eval)
