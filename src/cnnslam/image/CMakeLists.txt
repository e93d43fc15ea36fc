cnnslam_module(image SOURCES pyramid.cc depth_colour.cc DEPS cnnslam_util ${OpenCV_LIBS})
