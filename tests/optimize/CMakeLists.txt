cnnslam_test(test_optimize SOURCES test_pose_graph.cc DEPS cnnslam_optimize)
