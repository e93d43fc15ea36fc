cnnslam_test(test_cnn
  SOURCES test_model_card.cc test_depth_predictor.cc test_simulated_depth.cc test_segmenter.cc
  DEPS cnnslam_cnn cnnslam_io cnnslam_eval)
if(TARGET test_cnn)
  target_compile_definitions(test_cnn PRIVATE CNNSLAM_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
endif()

# `cnnslam predict`, through the built program.
cnnslam_test(test_cnn_cli SOURCES test_cli_predict.cc DEPS cnnslam_cnn cnnslam_io nlohmann_json::nlohmann_json)
if(TARGET test_cnn_cli AND TARGET cnnslam_cli)
  add_dependencies(test_cnn_cli cnnslam_cli)
  target_compile_definitions(test_cnn_cli PRIVATE CNNSLAM_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
endif()
