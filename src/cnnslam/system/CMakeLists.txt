cnnslam_module(system SOURCES odometry.cc
  DEPS cnnslam_tracking cnnslam_publish cnnslam_camera cnnslam_data cnnslam_image cnnslam_util ${OpenCV_LIBS} spdlog::spdlog)
