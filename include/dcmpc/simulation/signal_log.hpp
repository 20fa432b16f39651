#pragma once
// Preallocated per-tick log of named signals: one row per tick, one column per channel.
// Writing a row never allocates; rows beyond the capacity are dropped (and counted).
#include <string>
#include <vector>

namespace dcmpc {

class SignalLog {
 public:
  SignalLog(std::vector<std::string> channels, long capacity);
  int channel_count() const { return static_cast<int>(channels_.size()); }
  const std::vector<std::string>& channels() const { return channels_; }
  int index(const std::string& name) const;  ///< -1 if unknown (not for the hot path)
  long rows() const { return rows_; }
  long capacity() const { return capacity_; }
  long dropped_rows() const { return dropped_; }
  /// Start a new row; returns a pointer to channel_count() doubles (or to scratch if full).
  double* new_row();
  const double* data() const { return data_.data(); }
  void clear() { rows_ = 0; dropped_ = 0; }

 private:
  std::vector<std::string> channels_;
  long capacity_;
  long rows_ = 0;
  long dropped_ = 0;
  std::vector<double> data_;
  std::vector<double> scratch_;
};

}  // namespace dcmpc
