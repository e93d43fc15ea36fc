cnnslam_module(map SOURCES global_model.cc model_ply.cc render_points.cc DEPS cnnslam_camera cnnslam_geometry cnnslam_util ${OpenCV_LIBS} spdlog::spdlog)
