#include "dcmpc/simulation/signal_log.hpp"

namespace dcmpc {

SignalLog::SignalLog(std::vector<std::string> channels, long capacity)
    : channels_(std::move(channels)), capacity_(capacity),
      data_(static_cast<size_t>(capacity) * channels_.size(), 0.0), scratch_(channels_.size(), 0.0) {}

int SignalLog::index(const std::string& name) const {
  for (size_t i = 0; i < channels_.size(); ++i)
    if (channels_[i] == name) return static_cast<int>(i);
  return -1;
}

double* SignalLog::new_row() {
  if (rows_ >= capacity_) {
    ++dropped_;
    return scratch_.data();
  }
  return data_.data() + static_cast<size_t>(rows_++) * channels_.size();
}

}  // namespace dcmpc
