# End-to-end checks of the `cnnslam` program on bad input: each must end with one clear error line and exit 1.
cnnslam_test(test_app SOURCES test_cli_bad_input.cc test_cli_monocular.cc test_cli_config.cc DEPS cnnslam_io cnnslam_camera nlohmann_json::nlohmann_json)
if(TARGET test_app AND TARGET cnnslam_cli)
  add_dependencies(test_app cnnslam_cli)
endif()
