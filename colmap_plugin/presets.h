// Named configurations of the matcher, as hloc's `confs`: the command's --preset and the evaluation's SuperNCN
// methods (superncn_<name>) come from this one table, each written as the command-line flags it stands for.
#pragma once

#include <string>
#include <vector>

#include "matcher/superncn_matcher.h"
#include "refinement/keypoint_adjustment.h"

namespace superncn {

struct MatchPreset {
  // --preset NAME; the evaluation's method superncn_NAME ("default": superncn).
  std::string name;
  // One line: what it changes and what for.
  std::string summary;
  // The flags it stands for, as typed: "--keypoint_adaptation_warps=0".
  std::vector<std::string> flags;
  // false: stage 1's mutual nearest neighbours in place of neighbourhood consensus (an evaluation ablation, which
  // the command refuses).
  bool neighbourhood_consensus = true;
};

std::vector<MatchPreset> MatchPresets();
// Throws std::invalid_argument naming the presets.
MatchPreset FindMatchPreset(const std::string& name);
// "" for a preset the command takes (one with neighbourhood consensus), else why not (an unknown name lists the
// presets).
std::string CommandPresetProblem(const std::string& name);
// The presets the command takes, "name: summary" a line each (--help).
std::string CommandPresetHelp();
// The evaluation's method name of a preset: "superncn" or "superncn_<name>".
std::string PresetMethodName(const MatchPreset& preset);
// The preset of an evaluation method name ("superncn_no_lc" -> no_lc). Throws std::invalid_argument for another.
MatchPreset PresetOfMethodName(const std::string& method);
// `matcher` and `refinement` with the preset's flags applied on top.
void ApplyMatchPreset(const MatchPreset& preset, SuperNCNMatcherOptions* matcher,
                      KeypointAdjustmentOptions* refinement);

}  // namespace superncn
