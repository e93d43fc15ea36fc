cnnslam_module(map SOURCES global_model.cc surfel_fusion.cc model_mesh.cc model_ply.cc render_points.cc DEPS cnnslam_camera cnnslam_geometry cnnslam_util ${OpenCV_LIBS} spdlog::spdlog Open3D::Open3D)
