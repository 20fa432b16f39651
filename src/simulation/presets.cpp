#include "dcmpc/simulation/presets.hpp"

#include <stdexcept>

namespace dcmpc {

std::vector<std::string> preset_names() {
  std::vector<std::string> names;
  for (const PresetEntry& e : preset_table()) names.emplace_back(e.name);
  return names;
}

Preset preset(const std::string& name) {
  for (const PresetEntry& e : preset_table()) {
    if (name != e.name) continue;
    Preset p;
    p.name = e.name;
    p.description = e.description;
    e.apply(p);  // robot, gait, loop and the controller's own keys
    const RobotParameters& r = p.robot;
    p.nmpc.stage_time = p.loop.horizon_stage_time;
    p.nmpc.omega = r.omega();
    p.nmpc.cmp_per_hip_accel = Vec2(r.cmp_per_roll_accel(), r.cmp_per_pitch_accel());
    p.nmpc.limits.zmp_offset_max = Vec2(0.5 * r.foot_length, 0.5 * r.foot_width);
    e.apply(p);  // again: a [controller.limits] zmp_offset_max overrides the foot's
    p.nmpc.return_kp = p.loop.torso_return_pd ? r.torso.return_kp : 0.0;
    p.nmpc.return_kd = p.loop.torso_return_pd ? r.torso.return_kd : 0.0;
    return p;
  }
  std::string known;
  for (const PresetEntry& e : preset_table()) known += (known.empty() ? "" : ", ") + std::string(e.name);
  throw std::invalid_argument("controller.preset: no preset '" + name + "'; presets: " + known);
}

}  // namespace dcmpc
