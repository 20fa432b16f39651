#pragma once
// SwitchingController: one of several controllers is active; select() changes which, from the
// next compute() on (the live mode switches at a touchdown). Used where a Walker (which holds one
// Controller&) must change its controller without being rebuilt, from the current state.
//
// | member / parameter | unit | default | range                | meaning                                   |
// |--------------------|------|---------|----------------------|-------------------------------------------|
// | controllers        | -    | -       | 1..kMaxControllers   | the controllers (not owned, must outlive) |
// | active             | -    | 0       | [0, count)           | index of the controller in use            |
//
// horizon_length() is the largest of all (fixed at construction, so that the Walker's horizon
// reference serves every controller; a controller with a shorter or no horizon ignores the rest).
// name(), compute(), validate_input() and hip_interval() are those of the active controller.
// select() resets the newly active controller (its warm start is from before it was inactive).
// Real time: compute() and select() never allocate and never throw.
#include <algorithm>
#include <array>
#include <stdexcept>
#include <string>
#include <vector>

#include "dcmpc/controllers/controller.hpp"

namespace dcmpc {

class SwitchingController final : public Controller {
 public:
  static constexpr int kMaxControllers = 8;

  /// Throws std::invalid_argument when `controllers` is empty, longer than kMaxControllers, holds a
  /// null pointer, or `active` is outside [0, count).
  explicit SwitchingController(const std::vector<Controller*>& controllers, int active = 0) {
    if (controllers.empty() || static_cast<int>(controllers.size()) > kMaxControllers)
      throw std::invalid_argument("controllers: must hold 1 to 8 controllers, got " +
                                  std::to_string(controllers.size()));
    for (std::size_t i = 0; i < controllers.size(); ++i) {
      if (controllers[i] == nullptr) throw std::invalid_argument("controllers[" + std::to_string(i) + "]: is null");
      items_[i] = controllers[i];
      horizon_ = std::max(horizon_, controllers[i]->horizon_length());
    }
    count_ = static_cast<int>(controllers.size());
    if (active < 0 || active >= count_)
      throw std::invalid_argument("active: must be in [0, " + std::to_string(count_) + "), got " +
                                  std::to_string(active));
    active_ = active;
  }

  /// Make controller `index` the active one (reset first); false (and no change) outside [0, count).
  bool select(int index) noexcept {
    if (index < 0 || index >= count_) return false;
    if (index != active_) {
      items_[static_cast<std::size_t>(index)]->reset();
      active_ = index;
    }
    return true;
  }
  int active() const noexcept { return active_; }
  int count() const noexcept { return count_; }
  const Controller& controller(int index) const { return *items_.at(static_cast<std::size_t>(index)); }

  const char* name() const noexcept override { return current().name(); }
  void reset() noexcept override {
    for (int i = 0; i < count_; ++i) items_[static_cast<std::size_t>(i)]->reset();
  }
  int horizon_length() const noexcept override { return horizon_; }
  Status compute(const ControllerInput& in, ControllerOutput& out) noexcept override {
    return items_[static_cast<std::size_t>(active_)]->compute(in, out);
  }
  InputCheck validate_input(const ControllerInput& in) const noexcept override { return current().validate_input(in); }
  void hip_interval(const ControllerInput& in, Vec2& lo, Vec2& hi) const noexcept override {
    current().hip_interval(in, lo, hi);
  }

 private:
  const Controller& current() const noexcept { return *items_[static_cast<std::size_t>(active_)]; }
  std::array<Controller*, kMaxControllers> items_{};
  int count_ = 0;
  int active_ = 0;
  int horizon_ = 0;
};

}  // namespace dcmpc
