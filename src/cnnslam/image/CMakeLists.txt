cnnslam_module(image SOURCES pyramid.cc DEPS cnnslam_util ${OpenCV_LIBS})
