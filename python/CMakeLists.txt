# The Python module `cnnslam` in build/python (PYTHONPATH=build/python /usr/bin/python3 -c "import cnnslam").
pybind11_add_module(cnnslam_python cnnslam_python.cc)
set_target_properties(cnnslam_python PROPERTIES OUTPUT_NAME cnnslam LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python)
target_link_libraries(cnnslam_python PRIVATE cnnslam_system nlohmann_json::nlohmann_json)
