#pragma once
// Getting a card's weights into the user's cache (cnnslam models fetch): from a folder (a copy of
// ../shared/models, a USB stick) or a URL (a mirror you name; downloaded with curl), checked against the
// card's size and SHA-256 before it is moved into place. Nothing is fetched from a hard-coded address.
#include <filesystem>
#include <string>

#include "cnnslam/cnn/model_card.h"

namespace cnnslam::cnn {

// `from`: a folder holding <folder>/<file> or <file>; an http(s):// or file:// URL under which
// <folder>/<file> is; or "" for the card's own `url`. Returns the file in the cache (modelCacheDir()).
// Throws cnnslam::Error naming the card and what was tried.
std::filesystem::path fetchWeights(const WeightsInfo& info, const std::string& from);

}  // namespace cnnslam::cnn
