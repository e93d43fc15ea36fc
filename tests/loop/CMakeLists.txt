cnnslam_test(test_loop SOURCES test_loop_detector.cc test_hamming_matcher.cc test_refine_matches.cc ../support/orbit_views.cc DEPS cnnslam_loop cnnslam_synth)
