#include "core/pipeline/profile.h"

#include "core/pipeline/compare.h"
#include "core/pipeline/controller.h"
#include "core/simulation/scenario.h"
#include "plugins/register_builtins.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/util/error.h"
#include "tests/support/temp_dir.h"

namespace vical {
namespace {

using ::testing::HasSubstr;

class ProfileTest : public ::testing::Test {
 protected:
  std::string WriteProfile(const std::string& text) {
    const std::string p = (dir_.path() / "p.yaml").string();
    std::ofstream(p) << text;
    return p;
  }
  std::string Error(const std::string& text) {
    try {
      LoadProfile(WriteProfile(text));
    } catch (const vical::Error& e) {
      return e.what();
    }
    return "";
  }
  testing::TempDir dir_;
};

TEST_F(ProfileTest, DefaultsAndOverrides) {
  const Profile p = LoadProfile(WriteProfile(
      "schema_version: 1\ndata:\n  path: data/x\nestimation:\n  pose_spline: {order: 6, knots_per_second: 50}\n"
      "  fixed: [gravity_target]\nsolver:\n  max_iterations: 7\n"));
  EXPECT_EQ(p.data.path, (dir_.path() / "data/x").string());  // relative to the profile
  EXPECT_EQ(p.estimation.pose_knots_per_second, 50);
  EXPECT_EQ(p.estimation.bias_knots_per_second, CalibrationOptions().bias_knots_per_second);
  EXPECT_TRUE(p.estimation.fixed_groups.count("gravity_target"));
  EXPECT_EQ(p.solver.max_iterations, 7);
  EXPECT_THAT(ProfileToYaml(p), HasSubstr("knots_per_second: 50"));
}

// Found by fuzz/harnesses (profile): an empty path (the default, "not given") was resolved to the
// profile's own folder, so the effective YAML of `vical profile check` read back differently.
TEST_F(ProfileTest, EffectiveYamlReadsBackToItself) {
  const Profile p = LoadProfile(WriteProfile("schema_version: 1\ndata:\n  path: \"\"\n"));
  EXPECT_EQ(p.data.path, "");
  const std::string effective = ProfileToYaml(p);
  EXPECT_EQ(ProfileToYaml(LoadProfile(WriteProfile(effective))), effective);
}

// The direct camera error's section: read, echoed, and its bad values refused naming the key.
TEST_F(ProfileTest, DirectSectionIsReadEchoedAndChecked) {
  const Profile p = LoadProfile(WriteProfile(
      "schema_version: 1\nmodel:\n  camera_error: direct\ndirect:\n  psf_size: 3\n  psf: [0, 1, 0, 1, 4, 1, 0, 1, 0]\n"
      "  exposure_time_s: 0.004\n  max_pixels: 3000\n  clustered_sigma_window_s: 0.5\n"));
  const DirectErrorOptions& d = p.estimation.camera.direct;
  EXPECT_EQ(d.psf_size, 3);
  EXPECT_EQ(d.psf.size(), 9u);
  EXPECT_DOUBLE_EQ(d.exposure_time_s, 0.004);
  EXPECT_EQ(d.capture.max_pixels, 3000);
  EXPECT_DOUBLE_EQ(d.clustered_sigma_window_s, 0.5);
  const Profile back = LoadProfile(WriteProfile(ProfileToYaml(p)));
  EXPECT_EQ(back.estimation.camera.direct.psf, d.psf);
  EXPECT_EQ(ProfileToYaml(back), ProfileToYaml(p));
  EXPECT_THAT(Error("schema_version: 1\ndirect:\n  psf_size: 3\n  psf: [1, 2]\n"),
              HasSubstr("direct.psf has 2 values; psf_size 3 needs 9"));
  EXPECT_THAT(Error("schema_version: 1\ndirect:\n  exposure_time_s: 0.5\n"), HasSubstr("direct.exposure_time_s"));
  EXPECT_THAT(Error("schema_version: 1\ndirect:\n  blur: 3\n"), HasSubstr("blur_poses"));
  EXPECT_THAT(Error("schema_version: 1\ndirect:\n  clustered_sigma_window_s: -1\n"), HasSubstr("direct.clustered_sigma_window_s"));
}

// `vical compare` replaces the IMU model and its effects; the camera error's effects stay (the
// direct error's exposure time was dropped from every compared fit before).
TEST_F(ProfileTest, ComparedModelsKeepTheCameraErrorsEffects) {
  PluginRegistry registry;
  RegisterBuiltinPlugins(&registry);
  Profile p;
  p.model.camera_error = "direct";
  p.model.imu_effects = {"exposure-time", "vignetting"};
  const Profile q = ResolveEffects(WithImuModel(p, "intrinsic", registry), registry);
  EXPECT_EQ(q.model.camera_effects, (std::vector<std::string>{"exposure-time", "vignetting"}));
  EXPECT_EQ(q.model.imu_effects, registry.CreateImuModel("intrinsic")->effects());
  Profile r;
  r.model.imu_effects = {"rolling-shutter"};
  EXPECT_EQ(ResolveEffects(WithImuModel(r, "size-effect", registry), registry).model.camera_effects,
            (std::vector<std::string>{"rolling-shutter"}));
}

// Frames excluded by hand (the workbench writes them): read, echoed, and removed by ExcludeFrames,
// which refuses a camera or a timestamp the dataset does not have, naming the key.
TEST_F(ProfileTest, ExcludedFramesAreReadEchoedAndRemoved) {
  const Profile p = LoadProfile(WriteProfile(
      "schema_version: 1\ndata:\n  exclude_frames:\n    cam0: [1403636580863555584, 20]\n"));
  ASSERT_EQ(p.data.exclude_frames.at("cam0").size(), 2u);
  EXPECT_EQ(p.data.exclude_frames.at("cam0")[0], 1403636580863555584LL);
  EXPECT_EQ(LoadProfile(WriteProfile(ProfileToYaml(p))).data.exclude_frames, p.data.exclude_frames);
  EXPECT_THAT(Error("schema_version: 1\ndata:\n  exclude_frames:\n    cam0: [12.5]\n"),
              HasSubstr("data.exclude_frames.cam0': '12.5' is not a timestamp"));
  EXPECT_THAT(Error("schema_version: 1\ndata:\n  exclude_frames: [1, 2]\n"), HasSubstr("must map camera names"));

  Dataset d;
  d.source = "/data/rig";
  d.cameras.resize(1);
  d.cameras[0].name = "cam0";
  for (int64_t t : {10, 20, 30}) d.cameras[0].frames.push_back({t, std::vector<CornerObservation>(t / 10)});
  Profile q;
  q.data.exclude_frames["cam0"] = {20};
  Dataset e = d;
  ExcludeFrames(q, &e);
  ASSERT_EQ(e.cameras[0].frames.size(), 2u);
  EXPECT_EQ(e.cameras[0].frames[1].t_ns, 30);
  ASSERT_EQ(e.excluded_frames.size(), 1u);
  EXPECT_EQ(e.excluded_frames[0].t_ns, 20);
  EXPECT_EQ(e.excluded_frames[0].corners, 2);
  EXPECT_EQ(e.notes.size(), 1u);
  q.data.exclude_frames["cam0"] = {25};
  e = d;
  try {
    ExcludeFrames(q, &e);
    ADD_FAILURE() << "accepted a timestamp that is no frame";
  } catch (const vical::Error& x) {
    EXPECT_THAT(x.what(), HasSubstr("data.exclude_frames.cam0: 25 is not the timestamp of a frame"));
  }
  q.data.exclude_frames = {{"cam7", {10}}};
  e = d;
  try {
    ExcludeFrames(q, &e);
    ADD_FAILURE() << "accepted an unknown camera";
  } catch (const vical::Error& x) {
    EXPECT_THAT(x.what(), HasSubstr("no camera 'cam7' in /data/rig (its cameras: cam0)"));
  }
}

TEST_F(ProfileTest, UnknownKeyNamesFileLineKeyAndValidKeys) {
  const std::string e = Error("schema_version: 1\nsolver:\n  max_iterations: 3\n  max_iter: 4\n");
  EXPECT_THAT(e, HasSubstr((dir_.path() / "p.yaml").string() + ":4: unknown key 'max_iter' in 'solver'"));
  EXPECT_THAT(e, HasSubstr("valid keys: max_iterations, num_threads"));
  EXPECT_THAT(Error("schema_version: 1\nmodle: {}\n"), HasSubstr(":2: unknown key 'modle' in the profile (valid keys: schema_version, data, model"));
}

// DiscoveryOptions through the profile: what `vical discover` may do, every value overridable.
TEST_F(ProfileTest, DiscoverySectionSetsTheDiscoveryOptions) {
  const Profile p = LoadProfile(WriteProfile(
      "schema_version: 1\ndiscovery:\n  alpha: 0.001\n  max_steps: 2\n  min_relative_gain: 0.001\n"
      "  refit_function_tolerance: 1.0e-7\n  max_tries_per_step: 1\n  candidates: [time-drift, rolling-shutter]\n"));
  EXPECT_DOUBLE_EQ(p.discovery.alpha, 0.001);
  EXPECT_EQ(p.discovery.max_steps, 2);
  EXPECT_DOUBLE_EQ(p.discovery.min_relative_gain, 0.001);
  EXPECT_DOUBLE_EQ(p.discovery.refit_function_tolerance, 1e-7);
  EXPECT_EQ(p.discovery.max_tries_per_step, 1);
  EXPECT_EQ(p.discovery.candidates, (std::vector<std::string>{"time-drift", "rolling-shutter"}));
  EXPECT_DOUBLE_EQ(p.discovery.max_relative_inconsistency, DiscoveryOptions().max_relative_inconsistency);
  const std::string yaml = ProfileToYaml(p);
  EXPECT_THAT(yaml, HasSubstr("max_steps: 2"));
  EXPECT_THAT(yaml, HasSubstr("candidates: [time-drift, rolling-shutter]"));
  // The effective profile reads back to the same options.
  const Profile q = LoadProfile(WriteProfile(yaml));
  EXPECT_EQ(q.discovery.max_steps, 2);
  EXPECT_EQ(q.discovery.candidates, p.discovery.candidates);
  EXPECT_THAT(Error("schema_version: 1\ndiscovery:\n  alpha: 2\n"), HasSubstr(":3: discovery.alpha must be in (0, 1), got 2"));
  EXPECT_THAT(Error("schema_version: 1\ndiscovery:\n  max_step: 2\n"), HasSubstr(":3: unknown key 'max_step' in 'discovery'"));
  EXPECT_THAT(Error("schema_version: 1\ndiscovery:\n  max_steps: two\n"), HasSubstr("discovery.max_steps"));
}

TEST_F(ProfileTest, SchemaVersionIsRequiredAndChecked) {
  EXPECT_THAT(Error("data: {path: x}\n"), HasSubstr("the profile is missing key 'schema_version'"));
  EXPECT_THAT(Error("schema_version: 2\n"), HasSubstr(":1: schema_version 2 is not supported"));
}

TEST_F(ProfileTest, BadValuesAreNamed) {
  EXPECT_THAT(Error("schema_version: 1\nsolver: {max_iterations: many}\n"), HasSubstr(":2: 'solver.max_iterations' must be an integer"));
  EXPECT_THAT(Error("schema_version: 1\nestimation: {fixed: [gravity]}\n"),
              HasSubstr("unknown variable group 'gravity' in estimation.fixed (valid: T_cam_imu.rotation"));
  EXPECT_THAT(Error("schema_version: 1\nestimation: {pose_spline: {order: 12}}\n"), HasSubstr("pose_spline.order must be in [4, 8]"));
  EXPECT_THAT(Error("schema_version: 1\ninit: {T_cam_imu: [[1,0,0,0],[0,2,0,0],[0,0,1,0],[0,0,0,1]]}\n"),
              HasSubstr("is not a rigid transform"));
  EXPECT_THAT(Error("schema_version: 1\nsolver: [1, 2\n"), HasSubstr("YAML syntax error"));
}

// Every shipped profile and scenario is valid.
TEST(ShippedProfiles, AllLoad) {
  int profiles = 0, scenarios = 0;
  for (const auto& e : std::filesystem::recursive_directory_iterator(std::string(VICAL_SOURCE_DIR) + "/profiles")) {
    if (e.path().extension() != ".yaml") continue;
    if (e.path().string().find("/scenarios/") != std::string::npos) {
      EXPECT_NO_THROW(LoadScenario(e.path().string())) << e.path();
      ++scenarios;
    } else {
      EXPECT_NO_THROW(LoadProfile(e.path().string())) << e.path();
      ++profiles;
    }
  }
  EXPECT_GE(profiles, 8);
  EXPECT_GE(scenarios, 8);
}

TEST_F(ProfileTest, CameraSideEffectsGoToTheCameraErrorAndUnknownOnesListEveryKnownEffect) {
  PluginRegistry registry;
  RegisterBuiltinPlugins(&registry);
  const Profile p = ResolveEffects(
      LoadProfile(WriteProfile("schema_version: 1\nmodel:\n  imu_model: intrinsic\n  effects: [time-offset, "
                               "rolling-shutter, accel-scale-misalignment, camera-intrinsics]\n")),
      registry);
  EXPECT_THAT(p.model.imu_effects, ::testing::ElementsAre("accel-scale-misalignment"));
  EXPECT_THAT(p.model.camera_effects, ::testing::ElementsAre("rolling-shutter", "camera-intrinsics"));
  EXPECT_TRUE(p.model.time_offset);
  try {
    ResolveEffects(LoadProfile(WriteProfile("schema_version: 1\nmodel:\n  effects: [rolling-shuter]\n")), registry);
    FAIL();
  } catch (const vical::Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("p.yaml:3"));
    EXPECT_THAT(e.what(), HasSubstr("'rolling-shuter'"));
    EXPECT_THAT(e.what(), HasSubstr("rolling-shutter, target-scale"));
  }
}

// `vical profile check` takes model.effects as a calibration does: a camera-side effect passes (it
// was refused as "IMU model 'basic' has no effect" before), an unknown one is named with the known.
TEST_F(ProfileTest, ProfileCheckTakesCameraSideEffectsAndNamesUnknownOnes) {
  PluginRegistry registry;
  RegisterBuiltinPlugins(&registry);
  EXPECT_NO_THROW(CheckProfile(WriteProfile("schema_version: 1\nmodel:\n  effects: [time-offset, rolling-shutter]\n"),
                               &registry));
  try {
    CheckProfile(WriteProfile("schema_version: 1\nmodel:\n  effects: [mag-hard-iron]\n"), &registry);
    FAIL();
  } catch (const vical::Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("p.yaml:3"));
    EXPECT_THAT(e.what(), HasSubstr("nor any sensor plugin has an effect 'mag-hard-iron'"));
  }
}

// A rig (issue 14): data.cameras and model.tie_time_offsets in their forms, read back from the
// effective YAML, and their errors with file and line.
TEST_F(ProfileTest, RigCamerasAndTiedTimeOffsets) {
  Profile p = LoadProfile(WriteProfile(
      "schema_version: 1\ndata:\n  cameras: [cam1, cam0, cam2]\nmodel:\n  tie_time_offsets: [[cam0, cam1], [cam2, cam3]]\n"));
  EXPECT_THAT(p.data.cameras, ::testing::ElementsAre("cam1", "cam0", "cam2"));
  EXPECT_EQ(p.data.camera, "cam1");  // the reference
  ASSERT_EQ(p.model.tie_time_offsets.size(), 2u);
  EXPECT_THAT(p.model.tie_time_offsets[1], ::testing::ElementsAre("cam2", "cam3"));
  const std::string effective = ProfileToYaml(p);
  EXPECT_EQ(ProfileToYaml(LoadProfile(WriteProfile(effective))), effective);
  p = LoadProfile(WriteProfile("schema_version: 1\ndata:\n  cameras: all\nmodel:\n  tie_time_offsets: all\n"));
  EXPECT_THAT(p.data.cameras, ::testing::ElementsAre("all"));
  ASSERT_EQ(p.model.tie_time_offsets.size(), 1u);
  EXPECT_THAT(p.model.tie_time_offsets[0], ::testing::ElementsAre("all"));
  p = LoadProfile(WriteProfile("schema_version: 1\nmodel:\n  tie_time_offsets: [cam0, cam1]\n"));
  ASSERT_EQ(p.model.tie_time_offsets.size(), 1u);
  EXPECT_THAT(p.model.tie_time_offsets[0], ::testing::ElementsAre("cam0", "cam1"));

  EXPECT_THAT(Error("schema_version: 1\ndata:\n  cameras: [cam0, cam0]\n"),
              HasSubstr("p.yaml:3: data.cameras: camera 'cam0' is listed twice"));
  EXPECT_THAT(Error("schema_version: 1\ndata:\n  camera: cam1\n  cameras: [cam0, cam1]\n"),
              HasSubstr("data.camera ('cam1') is not the first of data.cameras ('cam0')"));
  EXPECT_THAT(Error("schema_version: 1\ndata:\n  cameras: []\n"), HasSubstr("p.yaml:3: 'data.cameras' is empty"));
  EXPECT_THAT(Error("schema_version: 1\nmodel:\n  tie_time_offsets: [[cam0, cam1], [cam1, cam2]]\n"),
              HasSubstr("p.yaml:3: model.tie_time_offsets: camera 'cam1' is listed twice"));
  EXPECT_THAT(Error("schema_version: 1\nmodel:\n  tie_time_offsets: [[cam0, all]]\n"), HasSubstr("'all' stands alone"));
}

// A rig's further IMUs (issue 14): data.imus and model.imus, read back from the effective YAML.
TEST_F(ProfileTest, RigImusAndTheirModels) {
  const Profile p = LoadProfile(WriteProfile(
      "schema_version: 1\ndata:\n  imus: [imu0, imu1, imu2]\nmodel:\n  imus:\n    imu1: {imu_model: size-effect, effects: "
      "[accel-axis-displacement]}\n    imu2: {imu_model: intrinsic}\n"));
  EXPECT_THAT(p.data.imus, ::testing::ElementsAre("imu0", "imu1", "imu2"));
  ASSERT_EQ(p.model.imus.size(), 2u);
  EXPECT_EQ(p.model.imus.at("imu1").imu_model, "size-effect");
  EXPECT_THAT(p.model.imus.at("imu1").effects, ::testing::ElementsAre("accel-axis-displacement"));
  EXPECT_TRUE(p.model.imus.at("imu2").effects.empty());
  const std::string effective = ProfileToYaml(p);
  EXPECT_EQ(ProfileToYaml(LoadProfile(WriteProfile(effective))), effective);
  EXPECT_THAT(Error("schema_version: 1\ndata:\n  imus: [imu0, imu0]\n"), HasSubstr("p.yaml:3: data.imus: IMU 'imu0' is listed twice"));
  EXPECT_THAT(Error("schema_version: 1\nmodel:\n  imus:\n    imu1: {model: basic}\n"),
              HasSubstr("unknown key 'model' in 'model.imus.imu1'"));
}

}  // namespace
}  // namespace vical
