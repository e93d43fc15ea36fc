cnnslam_test(test_camera SOURCES test_pinhole_camera.cc test_camera_yaml.cc DEPS cnnslam_camera)
