# End-to-end checks of the `cnnslam` program on bad input: each must end with one clear error line and exit 1.
cnnslam_test(test_app SOURCES test_cli_bad_input.cc test_cli_monocular.cc DEPS cnnslam_io cnnslam_camera nlohmann_json::nlohmann_json)
if(TARGET test_app AND TARGET cnnslam_cli)
  add_dependencies(test_app cnnslam_cli)
endif()
# The run's key-frame outputs (app/keyframe_outputs.cc), compiled into their own test.
cnnslam_test(test_app_outputs SOURCES test_keyframe_outputs.cc ../../app/keyframe_outputs.cc
             DEPS cnnslam spdlog::spdlog nlohmann_json::nlohmann_json)
if(TARGET test_app_outputs)
  target_include_directories(test_app_outputs PRIVATE ${PROJECT_SOURCE_DIR}/app)
endif()
