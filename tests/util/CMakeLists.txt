cnnslam_test(test_util SOURCES test_atomic_file.cc test_natural_order.cc test_text.cc test_worker.cc DEPS cnnslam_util)
