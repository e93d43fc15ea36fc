cnnslam_module(loop SOURCES loop_detector.cc hamming_matcher.cc refine_matches.cc DEPS cnnslam_camera cnnslam_geometry ${OpenCV_LIBS})
