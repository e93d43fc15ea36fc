cnnslam_module(publish SOURCES async_sink.cc DEPS cnnslam_data cnnslam_geometry cnnslam_util ${OpenCV_LIBS} Threads::Threads)
