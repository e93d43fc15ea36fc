cnnslam_test(test_depth SOURCES test_depth_warp.cc DEPS cnnslam_depth cnnslam_synth)
