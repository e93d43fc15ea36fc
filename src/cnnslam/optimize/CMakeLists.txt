cnnslam_module(optimize SOURCES pose_graph.cc bundle_adjustment.cc DEPS cnnslam_geometry cnnslam_util Ceres::ceres)
