cnnslam_test(test_geometry SOURCES test_so3.cc test_se3.cc test_sim3.cc DEPS cnnslam_geometry)
