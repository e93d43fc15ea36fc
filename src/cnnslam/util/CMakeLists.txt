cnnslam_module(util SOURCES atomic_file.cc status_line.cc process_memory.cc stop_signals.cc sha256.cc DEPS ${OpenCV_LIBS} spdlog::spdlog OpenSSL::Crypto)
