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
option(CNNSLAM_ASAN "Build with AddressSanitizer and UndefinedBehaviorSanitizer (float-cast-overflow included)" OFF)
option(CNNSLAM_FUZZ "Build the readers' libFuzzer targets only (clang; scripts/fuzz.sh)" OFF)
option(CNNSLAM_PYTHON "Build the Python module (pybind11) into build/python" ON)
# The static modules go into the Python module (a shared library) too.
if(CNNSLAM_PYTHON)
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
endif()

# Native code for the hot loops; the binaries are built where they run.
add_compile_options(-Wall -Wextra -Wno-unused-parameter)
if(CMAKE_BUILD_TYPE STREQUAL "Release")
  add_compile_options(-O3 -march=native)
endif()
# No fused multiply-adds chosen by the compiler: where GCC fuses a*b+c depends on what it inlined, so a
# change of code elsewhere in a function changed the last bits of its results, and through the odometry's
# thresholds the --sequential trajectory (7-Scenes ATE Sim(3) 0.070 -> 0.080 m for a change that computes
# nothing new). Without contraction the arithmetic is the source's, whatever is inlined.
add_compile_options(-ffp-contract=off)
if(CNNSLAM_TSAN)
  add_compile_options(-fsanitize=thread -g)
  add_link_options(-fsanitize=thread)
endif()
if(CNNSLAM_ASAN)
  if(CNNSLAM_TSAN)
    message(FATAL_ERROR "CNNSLAM_ASAN and CNNSLAM_TSAN cannot be combined")
  endif()
  # Any report is an error (no recovery), float-to-int conversions out of range included (not in -fsanitize=undefined).
  set(CNNSLAM_SANITIZE address,undefined,float-cast-overflow)
  add_compile_options(-fsanitize=${CNNSLAM_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=${CNNSLAM_SANITIZE})
endif()

if(CNNSLAM_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "CNNSLAM_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
  endif()
  if(CNNSLAM_TSAN OR CNNSLAM_ASAN)
    message(FATAL_ERROR "CNNSLAM_FUZZ brings its own sanitizers: not with CNNSLAM_TSAN or CNNSLAM_ASAN")
  endif()
  # Every module is instrumented for coverage and checked by ASan and UBSan; only the targets link libFuzzer.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined,float-cast-overflow -fno-sanitize-recover=all
                      -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined,float-cast-overflow)
  set(CNNSLAM_BUILD_TESTS OFF)
  set(CNNSLAM_BUILD_BENCH OFF)
  set(CNNSLAM_PYTHON OFF)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio video calib3d features2d dnn)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(TBB REQUIRED)
find_package(Ceres 2 REQUIRED)
find_package(Open3D REQUIRED)  # the global model's mesh (TSDF integration, marching cubes)
find_package(JPEG REQUIRED)  # a JPEG whose data ends early is refused (OpenCV pads it silently)
find_package(Threads REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)  # SHA-256 of the networks' weights
# The browser viewer's server: Debian's cpp-httplib (a shared library and its header; pkg-config only).
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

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
if(CNNSLAM_PYTHON AND NOT CNNSLAM_TSAN AND NOT CNNSLAM_ASAN AND NOT CNNSLAM_FUZZ)
  # Debian's interpreter (its numpy and its pybind11), not whichever python3 is first on PATH.
  if(NOT DEFINED PYTHON_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(PYTHON_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(pybind11 CONFIG)
  if(pybind11_FOUND)
    add_subdirectory(python)
  else()
    message(WARNING "pybind11 not found (Debian: pybind11-dev): no Python module")
  endif()
endif()

if(NOT CNNSLAM_TSAN AND NOT CNNSLAM_ASAN AND NOT CNNSLAM_FUZZ)
  include(cmake/install.cmake)
endif()
if(CNNSLAM_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

if(CNNSLAM_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(CNNSLAM_BUILD_BENCH)
  find_package(benchmark QUIET)
  add_subdirectory(bench)
endif()
