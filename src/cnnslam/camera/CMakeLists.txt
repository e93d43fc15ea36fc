cnnslam_module(camera SOURCES pinhole_camera.cc undistorter.cc camera_yaml.cc calibration_formats.cc
  DEPS cnnslam_util ${OpenCV_LIBS} yaml-cpp)
