add_executable(bench_tracking bench_tracking.cc)
target_link_libraries(bench_tracking PRIVATE cnnslam_system cnnslam_synth cnnslam_eval cnnslam_io TBB::tbb)
