if(TARGET cnnslam_cnn AND TARGET cnnslam_eval)
  add_executable(bench_cnn bench_cnn.cc)
  target_link_libraries(bench_cnn PRIVATE cnnslam_cnn cnnslam_io cnnslam_eval cnnslam_util)
  target_compile_definitions(bench_cnn PRIVATE CNNSLAM_MODELS_DIR="${PROJECT_SOURCE_DIR}/models"
                                               CNNSLAM_SHARED_DEFAULT="${PROJECT_SOURCE_DIR}/../shared")
endif()
