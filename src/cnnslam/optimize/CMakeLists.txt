cnnslam_module(optimize SOURCES pose_graph.cc DEPS cnnslam_geometry cnnslam_util Ceres::ceres)
