#include <gtest/gtest.h>

#include <string>

#include "cnnslam/util/text.h"

namespace util = cnnslam::util;

TEST(Text, AppendfAppendsFormattedText) {
  std::string s = "a ";
  util::appendf(s, "%d %.2f %s %zu%%", 3, 1.5, "x", size_t{7});
  EXPECT_EQ(s, "a 3 1.50 x 7%");
  util::appendf(s, "%s", "");
  EXPECT_EQ(s, "a 3 1.50 x 7%");
}

TEST(Text, AppendfKeepsLongTextWhole) {
  // A table row longer than any fixed buffer (a long file name) is not cut.
  const std::string name(3000, 'n');
  std::string s;
  util::appendf(s, "model %s: %d points\n", name.c_str(), 12);
  EXPECT_EQ(s, "model " + name + ": 12 points\n");
}
