#pragma once
// The NMPC presets for C++ -- the paper's Table I rows (flat-foot, point-foot, fig5-ankle,
// fig5-hip, fig5-step-position, fig5-step-timing, experiment) and every other nmpc preset file
// (e.g. the opt-in flat-foot-tuned) --, generated at build time by
// cmake/generate_presets.py from the same TOML files the Python package ships
// (python/dcmpc/presets/*.toml, `dcmpc presets`): one source for both languages.
//
// A Preset is the defaults of every parameter struct with the file's [robot], [gait],
// [simulation] and [controller] values applied, and the NMPC parameters made consistent with that
// robot and loop as the Python scenario builds them (dcmpc.controllers.nmpc.config.parameters):
// stage_time = loop.horizon_stage_time; omega = sqrt(g / z_c); cmp_per_hip_accel = (J_roll,
// J_pitch) / (m g); limits.zmp_offset_max = half the foot (length, width) unless the preset's
// [controller.limits] gives it; return_kp/kd = the robot's torso return PD when
// loop.torso_return_pd (else 0). Variant: consistent.
#include "dcmpc/controllers/nmpc/nmpc_parameters.hpp"
#include "dcmpc/model/robot.hpp"
#include "dcmpc/pattern/footstep_plan.hpp"
#include "dcmpc/simulation/loop_settings.hpp"

#include <string>
#include <vector>

namespace dcmpc {

struct Preset {
  std::string name;
  std::string description;  ///< the file's one-line description
  RobotParameters robot{};
  GaitParameters gait{};
  LoopSettings loop{};
  NmpcParameters nmpc{};
};

/// One generated preset: its name, description and the assignments of its TOML values.
struct PresetEntry {
  const char* name;
  const char* description;
  void (*apply)(Preset&);
};

/// The generated table, Table I order (build/.../presets_generated.cpp).
const std::vector<PresetEntry>& preset_table();

/// Names of the NMPC presets, Table I order first, then the others alphabetically.
std::vector<std::string> preset_names();

/// Preset `name` (see the header comment). Throws std::invalid_argument naming the known
/// presets when there is no such preset.
Preset preset(const std::string& name);

}  // namespace dcmpc
