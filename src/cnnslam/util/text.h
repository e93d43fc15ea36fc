#pragma once
// printf into a std::string, for the tables the library prints (any length; the format checked by the compiler).
#include <cstdarg>
#include <cstdio>
#include <string>

namespace cnnslam::util {

__attribute__((format(printf, 2, 0))) inline void vappendf(std::string& out, const char* format, va_list args) {
  va_list copy;
  va_copy(copy, args);
  const int n = std::vsnprintf(nullptr, 0, format, copy);
  va_end(copy);
  if (n <= 0) return;  // nothing, or an encoding error
  const size_t at = out.size();
  out.resize(at + static_cast<size_t>(n) + 1);
  std::vsnprintf(out.data() + at, static_cast<size_t>(n) + 1, format, args);
  out.resize(at + static_cast<size_t>(n));
}

// Appends to `out`.
__attribute__((format(printf, 2, 3))) inline void appendf(std::string& out, const char* format, ...) {
  va_list args;
  va_start(args, format);
  vappendf(out, format, args);
  va_end(args);
}

// A new string.
__attribute__((format(printf, 1, 2))) inline std::string formatf(const char* format, ...) {
  std::string out;
  va_list args;
  va_start(args, format);
  vappendf(out, format, args);
  va_end(args);
  return out;
}

}  // namespace cnnslam::util
