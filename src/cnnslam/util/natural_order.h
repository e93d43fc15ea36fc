#pragma once
// File names in the order a person numbers them: runs of digits compare by their value, so "2.png" comes before
// "10.png" (the names `ffmpeg -i video.mp4 %d.png` writes). Zero-padded names keep their plain order.
#include <string_view>

namespace cnnslam::util {

namespace detail {
inline bool isDigit(char c) { return c >= '0' && c <= '9'; }
}  // namespace detail

// A strict weak order: names equal in value but spelled differently ("01" and "1") fall back to plain order.
inline bool naturalLess(std::string_view a, std::string_view b) {
  size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (detail::isDigit(a[i]) && detail::isDigit(b[j])) {
      size_t ie = i, je = j;
      while (ie < a.size() && detail::isDigit(a[ie])) ++ie;
      while (je < b.size() && detail::isDigit(b[je])) ++je;
      size_t is = i, js = j;  // the runs without their leading zeros
      while (is + 1 < ie && a[is] == '0') ++is;
      while (js + 1 < je && b[js] == '0') ++js;
      const std::string_view da = a.substr(is, ie - is), db = b.substr(js, je - js);
      if (da.size() != db.size()) return da.size() < db.size();
      if (da != db) return da < db;
      i = ie;
      j = je;
    } else {
      if (a[i] != b[j]) return static_cast<unsigned char>(a[i]) < static_cast<unsigned char>(b[j]);
      ++i;
      ++j;
    }
  }
  if ((i < a.size()) != (j < b.size())) return j < b.size();
  return a < b;
}

}  // namespace cnnslam::util
