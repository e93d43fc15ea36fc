// TUM RGB-D file lists (rgb.txt, depth.txt: "timestamp filename") and their association, through
// io::openDataset on a folder of them. The input's text up to a line "---" is rgb.txt, the rest depth.txt.
#include <cmath>
#include <fstream>

#include "cnnslam/io/frame_source.h"
#include "cnnslam/io/list_dataset.h"
#include "fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace cnnslam;
  const std::string_view text = fuzz::asText(data, size);
  const auto cut = text.find("\n---\n");
  const std::string_view rgb = cut == std::string_view::npos ? text : text.substr(0, cut + 1);
  const auto root = fuzz::scratchDir() / "tum";
  std::filesystem::create_directories(root);
  std::ofstream(root / "rgb.txt", std::ios::binary | std::ios::trunc) << rgb;
  if (cut == std::string_view::npos) {
    std::filesystem::remove(root / "depth.txt");
  } else {
    std::ofstream(root / "depth.txt", std::ios::binary | std::ios::trunc) << text.substr(cut + 5);
  }
  fuzz::expectValueOrError([&] {
    const auto dataset = io::openDataset(root);
    if (!dataset || dataset->size() == 0) std::abort();  // an empty sequence is an error, not a dataset
    const auto* list = dynamic_cast<const io::ListDataset*>(dataset.get());
    if (!list) std::abort();  // a folder with rgb.txt is a TUM dataset or an error
    for (std::size_t i = 0; i < list->entries().size(); ++i) {
      const double t = list->entries()[i].timestamp_s;
      if (!std::isfinite(t) || (i > 0 && !(t > list->entries()[i - 1].timestamp_s))) std::abort();
    }
  });
  return 0;
}
