// Model cards (cnn::loadModelCard): the YAML that says what a network takes and gives. A card's weights must
// exist, so the scratch folder holds a small file `w.onnx` next to the card for the seed cards to name.
#include <cmath>
#include <fstream>

#include "cnnslam/cnn/model_card.h"
#include "fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace cnnslam;
  static const bool weights_written = [] {
    std::ofstream(fuzz::scratchDir() / "w.onnx", std::ios::binary) << "not a network, only a file to find";
    return true;
  }();
  (void)weights_written;
  const auto path = fuzz::writeInput(data, size, "card.yaml");
  fuzz::expectValueOrError([&] {
    const cnn::ModelCard card = cnn::loadModelCard(path);
    // What the network code relies on: sizes that make a tensor, finite normalisation, pixels inside the output.
    if (card.input_width < 1 || card.input_height < 1 || card.output_width < 1 || card.output_height < 1 ||
        card.output_channels < 1)
      std::abort();
    if (!std::isfinite(card.scale) || !std::isfinite(card.output_scale)) std::abort();
    for (int c = 0; c < 3; ++c)
      if (!std::isfinite(card.mean[c]) || !std::isfinite(card.std[c]) || card.std[c] == 0) std::abort();
    if (card.train_focal_px && !(std::isfinite(*card.train_focal_px) && *card.train_focal_px > 0)) std::abort();
    for (const auto& p : card.ignore_pixels)
      if (p.x < 0 || p.y < 0 || p.x >= card.output_width || p.y >= card.output_height) std::abort();
    if (card.task == cnn::Task::Segmentation && !card.palette_bgr.empty() &&
        card.palette_bgr.size() != card.class_names.size())
      std::abort();
  });
  return 0;
}
