cnnslam_module(publish DEPS cnnslam_geometry ${OpenCV_LIBS})
