# The Python API (python/), fed from Debian's interpreter with numpy and OpenCV (test fixtures only).
if(TARGET cnnslam_python AND EXISTS /usr/bin/python3)
  add_test(NAME Python.Api
           COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${PROJECT_BINARY_DIR}/python
                   /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_python_api.py ${PROJECT_BINARY_DIR}
                   ${PROJECT_SOURCE_DIR}/../shared)
  set_tests_properties(Python.Api PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
endif()
