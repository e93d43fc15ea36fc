cnnslam_module(synth SOURCES scene.cc texture.cc renderer.cc trajectory_gen.cc sequence_writer.cc
  DEPS cnnslam_camera cnnslam_io cnnslam_data cnnslam_util ${OpenCV_LIBS} TBB::tbb nlohmann_json::nlohmann_json)
