#pragma once
// What every reader's fuzz target shares. A reader takes a file, so the input is written to a scratch file
// (in /dev/shm where there is one: no disk in the loop) and the reader is called on its path, through the
// same checks a user's file goes through. The contract under test: a reader returns a value or throws
// cnnslam::Error; any other exception escapes to libFuzzer (an uncaught exception is a crash), and the
// sanitizers catch the rest.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <unistd.h>

#include "cnnslam/util/error.h"

namespace cnnslam::fuzz {

// A folder of this process's own, made once and removed at exit.
inline const std::filesystem::path& scratchDir() {
  static const std::filesystem::path dir = [] {
    std::error_code ec;
    std::filesystem::path base = std::filesystem::is_directory("/dev/shm", ec) ? std::filesystem::path("/dev/shm")
                                                                              : std::filesystem::temp_directory_path();
    auto d = base / ("cnnslam_fuzz_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    static struct Remove {
      std::filesystem::path p;
      ~Remove() {
        std::error_code e;
        std::filesystem::remove_all(p, e);
      }
    } remove{d};
    return d;
  }();
  return dir;
}

// Writes the input to scratchDir()/name (replacing what was there) and returns the path.
inline std::filesystem::path writeInput(const std::uint8_t* data, std::size_t size, const std::string& name) {
  const auto path = scratchDir() / name;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path;
}

inline std::string_view asText(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

// What the last input gave: "read" or the error's message (the replay prints it per seed).
inline std::string last_outcome;

// Runs `read`; a cnnslam::Error is a refusal (fine), anything else escapes.
template <typename Fn>
void expectValueOrError(Fn&& read) {
  try {
    read();
    last_outcome = "read";
  } catch (const cnnslam::Error& e) {
    last_outcome = std::string("error: ") + e.what();
  }
}

}  // namespace cnnslam::fuzz
