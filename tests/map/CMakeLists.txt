cnnslam_test(test_map SOURCES test_global_model.cc DEPS cnnslam_map cnnslam_synth)
