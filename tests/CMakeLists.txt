include(GoogleTest)
add_library(cnnslam_test_support STATIC support/test_support.cc)
target_include_directories(cnnslam_test_support PUBLIC support)
target_link_libraries(cnnslam_test_support PUBLIC GTest::gtest)
target_compile_definitions(cnnslam_test_support PRIVATE CNNSLAM_BIN_DEFAULT="${PROJECT_BINARY_DIR}/app/cnnslam")
if(CNNSLAM_TSAN)
  target_link_libraries(cnnslam_test_support PUBLIC cnnslam_tsan_serial $<TARGET_OBJECTS:cnnslam_tsan_serial>)
endif()

# Tests mirror src/cnnslam: one folder a module.
foreach(dir util geometry camera image data io synth cnn eval depth tracking publish map optimize loop system viewer app python fuzz)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
# cmake --install and a project of its own against the installed package.
if(NOT CNNSLAM_TSAN AND NOT CNNSLAM_ASAN)
  add_test(NAME Install.PackageBuildsAProjectOfItsOwn
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install/test_install.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
  set_tests_properties(Install.PackageBuildsAProjectOfItsOwn PROPERTIES TIMEOUT 300)
endif()
