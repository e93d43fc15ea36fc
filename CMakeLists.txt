cmake_minimum_required(VERSION 3.25)
project(cnnslam VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(CNNSLAM_BUILD_TESTS "Build the unit tests" ON)
option(CNNSLAM_BUILD_BENCH "Build the benchmarks" ON)
option(CNNSLAM_TSAN "Build with ThreadSanitizer" OFF)

# Native code for the hot loops; the binaries are built where they run.
add_compile_options(-Wall -Wextra -Wno-unused-parameter)
if(CMAKE_BUILD_TYPE STREQUAL "Release")
  add_compile_options(-O3 -march=native)
endif()
if(CNNSLAM_TSAN)
  add_compile_options(-fsanitize=thread -g)
  add_link_options(-fsanitize=thread)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio calib3d features2d dnn)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(TBB REQUIRED)
find_package(Ceres 2 REQUIRED)
find_package(Threads REQUIRED)

# Each folder under src/cnnslam is one module (an object library); together they form the
# library `cnnslam`. Tests link only the modules they exercise, so one module builds alone.
include(cmake/modules.cmake)
if(CNNSLAM_TSAN)
  # TBB's and OpenCV's parallel loops on the calling thread in sanitizer builds (see the file); an object
  # library, so its static initialiser is linked into the program and every test.
  add_library(cnnslam_tsan_serial OBJECT cmake/tsan_serial_libraries.cc)
  target_link_libraries(cnnslam_tsan_serial PUBLIC TBB::tbb ${OpenCV_LIBS})
endif()
add_subdirectory(src/cnnslam)
add_subdirectory(app)

if(CNNSLAM_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(CNNSLAM_BUILD_BENCH)
  find_package(benchmark QUIET)
  add_subdirectory(bench)
endif()
