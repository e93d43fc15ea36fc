cnnslam_test(test_camera SOURCES test_pinhole_camera.cc test_camera_yaml.cc test_calibration_formats.cc
  DEPS cnnslam_camera)
# The readers that give a calibration its image size (the io module, so a separate program).
cnnslam_test(test_camera_callers SOURCES test_calibration_callers.cc DEPS cnnslam_io)
if(TARGET test_camera)
  # The example camera files under examples/, loaded as a user would.
  target_compile_definitions(test_camera PRIVATE CNNSLAM_EXAMPLES_DIR="${PROJECT_SOURCE_DIR}/examples")
endif()
