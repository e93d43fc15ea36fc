cnnslam_module(loop SOURCES loop_detector.cc DEPS cnnslam_camera cnnslam_geometry ${OpenCV_LIBS})
