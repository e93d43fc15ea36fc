cnnslam_test(test_data SOURCES test_association.cc DEPS cnnslam_data)
