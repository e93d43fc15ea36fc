include(GoogleTest)
add_library(cnnslam_test_support STATIC support/test_support.cc)
target_include_directories(cnnslam_test_support PUBLIC support)
target_link_libraries(cnnslam_test_support PUBLIC GTest::gtest)
target_compile_definitions(cnnslam_test_support PRIVATE CNNSLAM_BIN_DEFAULT="${PROJECT_BINARY_DIR}/app/cnnslam")

# Tests mirror src/cnnslam: one folder a module.
foreach(dir util geometry camera image data io synth cnn eval depth tracking publish map optimize loop system app)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
