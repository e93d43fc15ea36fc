cnnslam_test(test_map SOURCES test_global_model.cc test_surfel_fusion.cc DEPS cnnslam_map cnnslam_synth)
