cnnslam_module(publish DEPS cnnslam_data cnnslam_geometry ${OpenCV_LIBS})
