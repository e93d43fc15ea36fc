cnnslam_test(test_publish SOURCES test_async_sink.cc DEPS cnnslam_publish cnnslam_util)
