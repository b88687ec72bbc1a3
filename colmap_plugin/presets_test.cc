#include "colmap_plugin/presets.h"

#include <gtest/gtest.h>

#include <CLI/CLI.hpp>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "colmap_plugin/match_pipeline_flags.h"

namespace superncn {
namespace {

MatchPipelineOptions Parse(std::vector<std::string> args) {
  MatchPipelineOptions o;
  CLI::App app;
  AddMatchPipelineFlags(&app, &o);
  args.insert(args.begin(), {"--database_path", "db.db", "--image_path", "images"});
  ParseMatchPipelineArguments(&app, args);
  return o;
}

TEST(MatchPresets, EveryPresetParsesAndNamesAreUnique) {
  std::set<std::string> names;
  for (const MatchPreset& preset : MatchPresets()) {
    EXPECT_TRUE(names.insert(preset.name).second) << preset.name;
    EXPECT_FALSE(preset.summary.empty()) << preset.name;
    SuperNCNMatcherOptions matcher;
    KeypointAdjustmentOptions refinement;
    EXPECT_NO_THROW(ApplyMatchPreset(preset, &matcher, &refinement)) << preset.name;
    EXPECT_EQ(PresetOfMethodName(PresetMethodName(preset)).name, preset.name);
  }
  EXPECT_EQ(PresetMethodName(FindMatchPreset("default")), "superncn");
  EXPECT_EQ(PresetMethodName(FindMatchPreset("no_lc")), "superncn_no_lc");
  EXPECT_THROW(FindMatchPreset("fastest"), std::invalid_argument);
  EXPECT_THROW(PresetOfMethodName("superncn_fastest"), std::invalid_argument);
  EXPECT_THROW(PresetOfMethodName("sift"), std::invalid_argument);
}

TEST(MatchPresets, APresetSetsItsFlagsOnTopOfTheGivenOptions) {
  SuperNCNMatcherOptions matcher;
  matcher.max_image_size = 512;  // the evaluation's own size stays
  KeypointAdjustmentOptions refinement;
  ApplyMatchPreset(FindMatchPreset("no_ha"), &matcher, &refinement);
  EXPECT_EQ(matcher.keypoint_adaptation_warps, 0);
  EXPECT_EQ(matcher.keypoint_nms_radius, 0);
  EXPECT_EQ(matcher.keypoint_map_blur, 0);  // the paper's keypoints: the one-pass map unsmoothed
  EXPECT_EQ(matcher.max_image_size, 512);
  EXPECT_EQ(matcher.local_consistency.max_residual, SuperNCNMatcherOptions{}.local_consistency.max_residual);
  ApplyMatchPreset(FindMatchPreset("no_lc"), &matcher, &refinement);
  EXPECT_EQ(matcher.local_consistency.max_residual, 0);
  SuperNCNMatcherOptions adapted;
  ApplyMatchPreset(FindMatchPreset("adapted"), &adapted, &refinement);
  EXPECT_EQ(adapted.keypoint_adaptation_warps, 8);  // the earlier defaults, against the defaults' one pass
  EXPECT_EQ(adapted.keypoint_map_blur, 0);
  EXPECT_EQ(SuperNCNMatcherOptions{}.keypoint_adaptation_warps, 0);
  EXPECT_FALSE(FindMatchPreset("no_nc").neighbourhood_consensus);
  EXPECT_TRUE(FindMatchPreset("no_lc").neighbourhood_consensus);
}

TEST(MatchPresets, TheCommandsFlagsWinOverItsPresetWhereverTheyStand) {
  const MatchPipelineOptions defaults = Parse({});
  EXPECT_EQ(defaults.matcher.keypoint_adaptation_warps, SuperNCNMatcherOptions{}.keypoint_adaptation_warps);
  const MatchPipelineOptions preset = Parse({"--preset", "no_ha"});
  EXPECT_EQ(preset.matcher.keypoint_adaptation_warps, 0);
  EXPECT_EQ(preset.matcher.keypoint_nms_radius, 0);
  EXPECT_EQ(preset.import.database_path, "db.db");
  for (const auto& args : {std::vector<std::string>{"--preset", "no_ha", "--keypoint_nms_radius", "2"},
                           std::vector<std::string>{"--keypoint_nms_radius=2", "--preset=no_ha"}}) {
    const MatchPipelineOptions o = Parse(args);
    EXPECT_EQ(o.matcher.keypoint_nms_radius, 2) << args.front();
    EXPECT_EQ(o.matcher.keypoint_adaptation_warps, 0) << args.front();
  }
}

// The command's (and the evaluation's base preset's) one check: presets with NC pass, the ablations without it and
// unknown names say why.
TEST(MatchPresets, CommandPresetProblemPassesThePresetsWithNCAlone) {
  EXPECT_EQ(CommandPresetProblem("default"), "");
  EXPECT_EQ(CommandPresetProblem("adapted"), "");
  EXPECT_EQ(CommandPresetProblem("no_nc"), "preset no_nc is an evaluation ablation");
  EXPECT_NE(CommandPresetProblem("fastest").find("expected one of default"), std::string::npos);
}

TEST(MatchPresets, TheCommandRefusesAnUnknownPresetAndTheAblationsWithoutNC) {
  for (const std::string name : {"fastest", "no_nc", "no_nc_lc"}) {
    try {
      Parse({"--preset", name});
      ADD_FAILURE() << name << " accepted";
    } catch (const CLI::ParseError& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  }
  CLI::App app;
  MatchPipelineOptions o;
  AddMatchPipelineFlags(&app, &o);
  EXPECT_EQ(app.get_option("--preset")->get_description().find("no_nc"), std::string::npos);
  EXPECT_NE(app.get_option("--preset")->get_description().find("no_ha"), std::string::npos);
}

}  // namespace
}  // namespace superncn
