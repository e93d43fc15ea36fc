cnnslam_module(cnn
  SOURCES model_card.cc model_fetch.cc onnx_network.cc depth_predictor.cc segmenter.cc simulated_depth.cc
  DEPS cnnslam_camera cnnslam_util ${OpenCV_LIBS} yaml-cpp Threads::Threads)
