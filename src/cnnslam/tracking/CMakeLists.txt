cnnslam_module(tracking SOURCES reference_frame.cc direct_tracker.cc
  DEPS cnnslam_image cnnslam_camera cnnslam_geometry cnnslam_util ${OpenCV_LIBS} spdlog::spdlog)
