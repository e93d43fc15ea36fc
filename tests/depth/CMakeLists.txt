cnnslam_test(test_depth SOURCES test_depth_warp.cc test_depth_correction.cc
             DEPS cnnslam_depth cnnslam_image cnnslam_synth)
