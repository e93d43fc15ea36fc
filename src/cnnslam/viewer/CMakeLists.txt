# httplib.h comes from Debian's libcpp-httplib-dev (header-only).
cnnslam_module(viewer SOURCES viewer_state.cc web_server.cc page.cc
  DEPS cnnslam_publish cnnslam_io cnnslam_map cnnslam_camera cnnslam_util nlohmann_json::nlohmann_json
       ${OpenCV_LIBS} spdlog::spdlog Threads::Threads PkgConfig::HTTPLIB)
