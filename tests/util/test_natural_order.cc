#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "cnnslam/util/natural_order.h"

using cnnslam::util::naturalLess;

TEST(NaturalOrder, NumbersCompareByValue) {
  std::vector<std::string> names = {"10.png", "2.png", "1.png", "100.png", "frame9.jpg", "frame10.jpg", "11.png"};
  std::sort(names.begin(), names.end(), naturalLess);
  const std::vector<std::string> expected = {"1.png",  "2.png",      "10.png",     "11.png",
                                             "100.png", "frame9.jpg", "frame10.jpg"};
  EXPECT_EQ(names, expected);
}

TEST(NaturalOrder, ZeroPaddedNamesKeepTheirPlainOrderAndTheOrderIsStrict) {
  std::vector<std::string> padded = {"frame-000010.png", "frame-000002.png", "frame-000100.png", "frame-000001.png"};
  std::vector<std::string> plain = padded;
  std::sort(padded.begin(), padded.end(), naturalLess);
  std::sort(plain.begin(), plain.end());
  EXPECT_EQ(padded, plain);
  // Equal values spelled differently are still ordered (one way only), and nothing is less than itself.
  EXPECT_NE(naturalLess("01.png", "1.png"), naturalLess("1.png", "01.png"));
  EXPECT_FALSE(naturalLess("7.png", "7.png"));
  EXPECT_TRUE(naturalLess("a", "a1"));
  EXPECT_FALSE(naturalLess("a1", "a"));
  EXPECT_TRUE(naturalLess("img2_5.png", "img2_10.png"));
  EXPECT_TRUE(naturalLess("18446744073709551616999.png", "184467440737095516169990.png"));  // beyond 64 bits
}
