cnnslam_module(camera SOURCES pinhole_camera.cc undistorter.cc camera_yaml.cc
  DEPS cnnslam_util ${OpenCV_LIBS} yaml-cpp)
