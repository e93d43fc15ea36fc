cnnslam_test(test_system SOURCES test_odometry.cc test_monocular.cc DEPS cnnslam_system cnnslam_synth cnnslam_eval)
