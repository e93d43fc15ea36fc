# A project of its own against the installed cnnslam (tests/install/test_install.sh builds it).
cmake_minimum_required(VERSION 3.25)
project(cnnslam_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(cnnslam 0.1 REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE cnnslam::cnnslam_system)
