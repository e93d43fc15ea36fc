cnnslam_module(eval SOURCES stats.cc ate.cc rpe.cc depth_metrics.cc depth_files.cc plot_svg.cc report.cc surface_metrics.cc file_reports.cc
  DEPS cnnslam_io cnnslam_data cnnslam_util ${OpenCV_LIBS} nlohmann_json::nlohmann_json)
# GCC 12 reports false -Wmaybe-uninitialized / -Warray-bounds inside Eigen's AVX-512 code, which
# Eigen::umeyama instantiates.
if(TARGET cnnslam_eval AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(ate.cc TARGET_DIRECTORY cnnslam_eval
    PROPERTIES COMPILE_OPTIONS "-Wno-maybe-uninitialized;-Wno-array-bounds")
endif()
