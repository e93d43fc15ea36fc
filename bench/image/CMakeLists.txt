if(TARGET benchmark::benchmark)
  add_executable(bench_pyramid bench_pyramid.cc)
  target_link_libraries(bench_pyramid PRIVATE cnnslam_image benchmark::benchmark benchmark::benchmark_main)
endif()
