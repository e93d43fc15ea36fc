cnnslam_test(test_viewer SOURCES test_viewer_state.cc DEPS cnnslam_viewer)
# The page in a real headless browser (software WebGL) against a live run and a finished one.
if(TARGET cnnslam_cli AND EXISTS /usr/bin/python3)
  add_test(NAME Viewer.Browser COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_viewer_browser.py ${PROJECT_BINARY_DIR})
  set_tests_properties(Viewer.Browser PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
endif()
