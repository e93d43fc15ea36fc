cnnslam_module(system SOURCES odometry.cc cnn_depth_source.cc keyframe_graph.cc keyframe_maps.cc keyframe_store.cc model_builder.cc system.cc system_config.cc run_evaluation.cc run_files.cc prediction_run.cc map_file.cc
  DEPS cnnslam_tracking cnnslam_publish cnnslam_depth cnnslam_cnn cnnslam_camera cnnslam_data cnnslam_image
       cnnslam_optimize cnnslam_loop cnnslam_map cnnslam_eval cnnslam_io cnnslam_util nlohmann_json::nlohmann_json yaml-cpp ${OpenCV_LIBS} spdlog::spdlog)
