cnnslam_module(depth SOURCES depth_warp.cc epipolar_stereo.cc DEPS cnnslam_image cnnslam_camera cnnslam_geometry ${OpenCV_LIBS})
