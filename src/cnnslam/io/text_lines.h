#pragma once
// The line loop every text format here shares (TUM lists and trajectories, ICL-NUIM associations, times.txt):
// blank lines and '#' comments are skipped, and each data line comes with its 1-based number for messages.
#include <istream>
#include <string>

namespace cnnslam::io {

template <typename Fn>  // Fn: void(std::string& line, int line_no)
void forEachDataLine(std::istream& in, Fn&& fn) {
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    fn(line, line_no);
  }
}

}  // namespace cnnslam::io
