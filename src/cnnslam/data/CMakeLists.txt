cnnslam_module(data SOURCES association.cc DEPS cnnslam_geometry ${OpenCV_LIBS})
