cnnslam_test(test_image SOURCES test_pyramid.cc DEPS cnnslam_image)
