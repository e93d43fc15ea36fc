cnnslam_test(test_util SOURCES test_atomic_file.cc DEPS cnnslam_util)
