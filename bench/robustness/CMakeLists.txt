# The robustness benchmark's variant maker (bench_robustness.sh drives it and the CLI).
add_executable(make_variant make_variant.cc)
target_link_libraries(make_variant PRIVATE opencv_core opencv_imgcodecs)
