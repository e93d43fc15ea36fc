cnnslam_test(test_image SOURCES test_pyramid.cc test_depth_colour.cc DEPS cnnslam_image)
