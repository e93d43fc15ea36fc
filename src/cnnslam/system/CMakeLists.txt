cnnslam_module(system SOURCES odometry.cc cnn_depth_source.cc keyframe_graph.cc
  DEPS cnnslam_tracking cnnslam_publish cnnslam_depth cnnslam_cnn cnnslam_camera cnnslam_data cnnslam_image
       cnnslam_optimize cnnslam_loop cnnslam_util ${OpenCV_LIBS} spdlog::spdlog)
