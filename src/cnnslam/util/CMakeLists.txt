cnnslam_module(util SOURCES atomic_file.cc DEPS ${OpenCV_LIBS} spdlog::spdlog)
