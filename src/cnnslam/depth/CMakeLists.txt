cnnslam_module(depth SOURCES depth_warp.cc epipolar_stereo.cc depth_correction.cc DEPS cnnslam_util cnnslam_image cnnslam_camera cnnslam_geometry ${OpenCV_LIBS})
