add_executable(bench_stereo bench_stereo.cc)
target_link_libraries(bench_stereo PRIVATE cnnslam_depth cnnslam_cnn cnnslam_io cnnslam_eval cnnslam_camera)
target_compile_definitions(bench_stereo PRIVATE CNNSLAM_MODELS_DIR="${PROJECT_SOURCE_DIR}/models"
                                                CNNSLAM_SHARED_DEFAULT="${PROJECT_SOURCE_DIR}/../shared")
