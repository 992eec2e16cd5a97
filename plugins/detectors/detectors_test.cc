// Target detection on the real images of ../shared/data/images (skipped where that folder is
// absent): tag and corner counts, point ids checked against the geometry (PnP with the EuRoC
// camera), ids that stay with their corners when the image is turned, and refusals.
#include <gtest/gtest.h>

#include <cstdio>
#include <Eigen/Geometry>
#include <algorithm>
#include <filesystem>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/estimator/initializer.h"
#include "core/simulation/render.h"
#include "core/util/error.h"
#include "plugins/camera_models/pinhole/pinhole_camera.h"
#include "plugins/detectors/aprilgrid_detector.h"
#include "plugins/detectors/checkerboard_detector.h"
#include "plugins/detectors/grey_image.h"

namespace vical {
namespace {

const std::string kImages = std::string(VICAL_SHARED_DATA) + "/images/";

cv::Mat Load(const std::string& name) {
  const std::string path = kImages + name;
  if (!std::filesystem::exists(path)) return {};
  cv::Mat m = cv::imread(path, cv::IMREAD_UNCHANGED);
  EXPECT_FALSE(m.empty()) << path;
  return m;
}


#define SKIP_WITHOUT_IMAGES(m) \
  if ((m).empty()) GTEST_SKIP() << "real images not found under " << kImages << " (../shared/data absent)"

std::shared_ptr<const AprilGridTarget> EurocGrid() { return std::make_shared<AprilGridTarget>(6, 6, 0.088, 0.3); }

// Every detected point's position after a half turn of the image is the turned position of the
// same id in the original: ids stay with their physical corners.
void ExpectIdsFollowAHalfTurn(const TargetDetector& det, const cv::Mat& image) {
  cv::Mat turned;
  cv::rotate(image, turned, cv::ROTATE_180);
  const TargetDetection a = det.Detect(ViewOf(image)), b = det.Detect(ViewOf(turned));
  ASSERT_TRUE(a.accepted && b.accepted) << a.reason << " / " << b.reason;
  std::map<int, Eigen::Vector2d> pos;
  for (size_t i = 0; i < a.ids.size(); ++i) pos[a.ids[i]] = a.uv[i];
  int matched = 0;
  for (size_t i = 0; i < b.ids.size(); ++i) {
    const auto it = pos.find(b.ids[i]);
    if (it == pos.end()) continue;
    const Eigen::Vector2d expected(image.cols - 1 - it->second.x(), image.rows - 1 - it->second.y());
    EXPECT_LT((b.uv[i] - expected).norm(), 0.5) << "id " << b.ids[i];
    ++matched;
  }
  EXPECT_GE(matched, static_cast<int>(a.ids.size()) * 9 / 10);
}

TEST(AprilGridDetector, FindsAll36TagsOnEurocWithIdsMatchingTheGeometry) {
  const cv::Mat img = Load("aprilgrid/euroc_0.png");
  SKIP_WITHOUT_IMAGES(img);
  const auto grid = EurocGrid();
  AprilGridDetector det(grid);
  const TargetDetection d = det.Detect(ViewOf(img));
  EXPECT_TRUE(d.accepted) << d.reason;
  EXPECT_EQ(d.ids.size(), 144u) << "all 36 tags";
  // With EuRoC's cam0 intrinsics, PnP on the detected ids reprojects to well under a pixel: a wrong
  // corner order or id layout would not fit at all.
  PinholeCamera cam({458.654, 457.296, 367.215, 248.375}, "radtan", {-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05},
                    752, 480);
  CameraFrame f;
  for (size_t i = 0; i < d.ids.size(); ++i) f.corners.push_back({d.ids[i], d.uv[i]});
  Pose T;
  double rms = 0;
  ASSERT_TRUE(EstimateFramePose(cam, *grid, f, 5.0, &T, &rms));
  EXPECT_LT(rms, 0.3);
  ExpectIdsFollowAHalfTurn(det, img);
}

TEST(AprilGridDetector, ReadsOtherEurocFrames) {
  for (const char* name : {"aprilgrid/euroc_cam_april_cam0.png", "aprilgrid/euroc_cam_april_1.png"}) {
    const cv::Mat img = Load(name);
    SKIP_WITHOUT_IMAGES(img);
    const TargetDetection d = AprilGridDetector(EurocGrid()).Detect(ViewOf(img));
    EXPECT_TRUE(d.accepted) << name << ": " << d.reason;
    // Four corners per accepted tag, less any the refinement guard dropped (a corner that moved to
    // another image corner while being refined).
    const size_t tags = static_cast<size_t>(d.elements_found - d.elements_rejected);
    EXPECT_LE(d.ids.size(), 4 * tags) << name;
    EXPECT_GE(d.ids.size(), 4 * tags - 4) << name;
  }
}

TEST(AprilGridDetector, FindsAll36TagsOn16BitFisheyeFrames) {
  for (const char* name : {"aprilgrid/tumvi_16bit_0.png", "aprilgrid/tumvi_16bit_r45.png"}) {
    const cv::Mat img = Load(name);
    SKIP_WITHOUT_IMAGES(img);
    ASSERT_EQ(img.elemSize1(), 2u) << name << " should be 16-bit";
    const TargetDetection d = AprilGridDetector(EurocGrid()).Detect(ViewOf(img));
    EXPECT_TRUE(d.accepted) << name << ": " << d.reason;
    EXPECT_EQ(d.ids.size(), 144u) << name << ": " << d.ids.size() / 4 << " of 36 tags";
  }
}

TEST(AprilGridDetector, SeesBothBoardsOfThePhoneImage) {
  const cv::Mat img = Load("aprilgrid/phone_two_boards.png");
  SKIP_WITHOUT_IMAGES(img);
  const TargetDetection d = AprilGridDetector(EurocGrid()).Detect(ViewOf(img));
  EXPECT_EQ(d.elements_found, 72) << d.reason;
}

TEST(AprilGridDetector, RejectsFramesWithTooFewTags) {
  cv::Mat img = Load("aprilgrid/euroc_0.png");
  SKIP_WITHOUT_IMAGES(img);
  // Keep the left sixth of the image: a column of tags, fewer than max(6, 6) + 1 = 7.
  img(cv::Rect(img.cols / 6, 0, img.cols - img.cols / 6, img.rows)).setTo(cv::Scalar::all(255));
  const TargetDetection d = AprilGridDetector(EurocGrid()).Detect(ViewOf(img));
  EXPECT_FALSE(d.accepted);
  EXPECT_NE(d.reason.find("fewer than the 7 needed"), std::string::npos) << d.reason;
}

TEST(CheckerboardDetector, FindsTheOpenCvAndKalibrBoards) {
  if (!std::filesystem::exists(kImages + "checkerboard"))
    GTEST_SKIP() << "real images not found under " << kImages << " (../shared/data absent)";
  int images = 0;
  for (const auto& entry : std::filesystem::directory_iterator(kImages + "checkerboard")) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("opencv_left", 0) != 0) continue;
    const cv::Mat img = Load("checkerboard/" + name);
    const TargetDetection d =
        CheckerboardDetector(std::make_shared<CheckerboardTarget>(6, 9, 0.025, 0.025)).Detect(ViewOf(img));
    EXPECT_TRUE(d.accepted) << name << ": " << d.reason;
    EXPECT_EQ(d.ids.size(), 54u) << name;
    ++images;
  }
  if (images == 0) GTEST_SKIP() << "real images not found under " << kImages;
  const cv::Mat kalibr = Load("checkerboard/kalibr_9x8.jpg");
  const TargetDetection d =
      CheckerboardDetector(std::make_shared<CheckerboardTarget>(8, 9, 0.02, 0.02)).Detect(ViewOf(kalibr));
  EXPECT_TRUE(d.accepted) << d.reason;
  EXPECT_EQ(d.ids.size(), 72u);
}

TEST(CheckerboardDetector, IdsStayWithTheirCornersWhenTheBoardIsTurned) {
  const cv::Mat img = Load("checkerboard/opencv_left01.jpg");
  SKIP_WITHOUT_IMAGES(img);
  ExpectIdsFollowAHalfTurn(CheckerboardDetector(std::make_shared<CheckerboardTarget>(6, 9, 0.025, 0.025)), img);
}

TEST(CheckerboardDetector, RefusesABoardWhoseIdsAreAmbiguous) {
  try {
    CheckerboardDetector det(std::make_shared<CheckerboardTarget>(6, 8, 0.02, 0.02));
    FAIL() << "a 6x8 board looks the same after a half turn";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("ambiguous"), std::string::npos) << e.what();
  }
}

TEST(TargetDetector, RefusesUnsupportedImages) {
  const std::vector<uint8_t> px(16 * 16 * 2, 0);
  ImageView v;
  v.width = v.height = 16;
  v.channels = 2;
  v.stride = 32;
  v.data = px.data();
  EXPECT_THROW(AprilGridDetector(EurocGrid()).Detect(v), Error);
  v.channels = 1;
  v.bytes_per_channel = 4;
  EXPECT_THROW(AprilGridDetector(EurocGrid()).Detect(v), Error);
}

// Rendered images with known corners: a target 0.7 m in front of EuRoC's cam0 (pinhole-radtan),
// tilted, 4x4 anti-aliasing, noise of 2 grey levels; the detected corners against the projections
// of the true points.
struct CornerErrors {
  size_t expected = 0, detected = 0;
  double median = 0, p90 = 0;
};

CornerErrors RenderAndDetect(const Target& target, const TargetDetector& det, double blur) {
  PinholeCamera cam({458.654, 457.296, 367.215, 248.375}, "radtan", {-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05},
                    752, 480);
  const Pose T_cam_target =
      TargetFacingCamera(target, Eigen::Vector3d(0.01, -0.02, 0.7), 0.35 * Eigen::Vector3d(1, 0.6, 0.1).normalized());
  RenderOptions o;
  o.blur_sigma_px = blur;
  o.noise_sigma = 2.0;
  const RenderedImage img = RenderTarget(cam, target, T_cam_target, o);
  const TargetDetection d = det.Detect(img.view());
  CornerErrors e;
  e.expected = static_cast<size_t>(target.num_points());
  e.detected = d.ids.size();
  std::vector<double> err;
  for (size_t i = 0; i < d.ids.size(); ++i) {
    Eigen::Vector2d uv;
    EXPECT_TRUE(cam.Project(T_cam_target * target.Point(d.ids[i]), &uv));
    err.push_back((d.uv[i] - uv).norm());
  }
  std::sort(err.begin(), err.end());
  if (!err.empty()) {
    e.median = err[err.size() / 2];
    e.p90 = err[err.size() * 9 / 10];
  }
  return e;
}

TEST(RenderedTargets, CornersAreSubPixelAccurateOnSharpImagesAndDegradeWithBlur) {
  const auto grid = EurocGrid();
  const auto board = std::make_shared<CheckerboardTarget>(6, 9, 0.04, 0.04);
  const AprilGridDetector grid_det(grid);
  const CheckerboardDetector board_det(board);
  for (const double blur : {0.0, 0.5, 1.0, 1.5, 2.0}) {
    const CornerErrors a = RenderAndDetect(*grid, grid_det, blur), c = RenderAndDetect(*board, board_det, blur);
    std::printf("blur %.1f px: aprilgrid %zu/%zu corners, median %.3f px, 90%% %.3f px; checkerboard %zu/%zu, median "
                "%.3f px, 90%% %.3f px\n",
                blur, a.detected, a.expected, a.median, a.p90, c.detected, c.expected, c.median, c.p90);
    // Up to 1 px of blur every corner is found to better than 0.1 px (median); beyond, AprilGrid
    // tags start to be lost (the figures printed above).
    if (blur <= 1.0) {
      EXPECT_EQ(a.detected, a.expected) << "blur " << blur;
      EXPECT_EQ(c.detected, c.expected) << "blur " << blur;
      EXPECT_LT(a.median, 0.1) << "blur " << blur;
      EXPECT_LT(c.median, 0.1) << "blur " << blur;
    }
  }
}

}  // namespace
}  // namespace vical
