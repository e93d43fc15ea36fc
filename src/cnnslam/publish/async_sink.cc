#include "cnnslam/publish/async_sink.h"

#include <utility>

namespace cnnslam::publish {

AsyncSink::AsyncSink(OutputSink& inner, std::string name, int capacity)
    : worker_(std::move(name), capacity < 1 ? 1 : capacity, [&inner](Item& item) { deliver(inner, item); }) {}

void AsyncSink::deliver(OutputSink& inner, const Item& item) {
  if (const auto* f = std::get_if<FrameReport>(&item)) inner.onFrame(*f);
  else if (const auto* k = std::get_if<KeyframeReport>(&item)) inner.onKeyframe(*k);
  else inner.onKeyframePoses(std::get<KeyframePosesReport>(item));
}

}  // namespace cnnslam::publish
