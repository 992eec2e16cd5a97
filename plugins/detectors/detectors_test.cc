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
#include <opencv2/imgproc.hpp>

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

// A rendered sequence for the tracker: a 6x7 board (7 cm squares) 0.9 m in front of EuRoC's cam0,
// moving across the image with 3 ms of motion blur, leaving it to the right, coming back turned by
// half a turn about the optical axis, and partly covered by a grey card for a while.
struct Sequence {
  std::vector<RenderedImage> images;
  std::vector<Pose> T_cam_target;
  std::vector<bool> occluded;
};

Sequence RenderSequence(const PinholeCamera& cam, const CheckerboardTarget& board, int frames) {
  Sequence s;
  const PixelRays rays = ComputePixelRays(cam);
  auto pose_at = [&](double t) {
    // 0..2 s: sweep right until the board leaves; 2..3 s: out of view while it turns; 3..6 s: back.
    const double x = t < 2.5 ? -0.25 + 0.45 * t : 0.9 - 0.3 * (t - 2.5);
    const double turn = t < 2.5 ? 0.0 : M_PI;
    return TargetFacingCamera(board, Eigen::Vector3d(x, 0.03 * std::sin(2 * t), 0.9 + 0.05 * std::sin(t)),
                              Eigen::Vector3d(0.25 * std::sin(1.3 * t), 0.2 * std::cos(0.9 * t), turn + 0.3 * std::sin(0.7 * t)));
  };
  RenderOptions o;
  o.supersampling = 2;
  o.blur_sigma_px = 0.6;
  o.noise_sigma = 2.0;
  o.light_gradient_x = 0.3;
  for (int k = 0; k < frames; ++k) {
    const double t = 0.05 * k;
    std::vector<Pose> exposure;
    for (int j = 0; j < 4; ++j) exposure.push_back(pose_at(t + 0.003 * ((j + 0.5) / 4 - 0.5)));
    o.seed = 100 + k;
    RenderedImage img = RenderTargetDuringExposure(rays, board, exposure, o);
    // A grey card over the middle of the board for frames 90-99.
    const bool occluded = k >= 90 && k < 100;
    if (occluded) {
      Eigen::Vector2d c;
      cam.Project(pose_at(t) * board.Point(2 * 7 + 3), &c);
      for (int y = std::max(0, int(c.y()) - 25); y < std::min(img.height, int(c.y()) + 25); ++y)
        for (int x = std::max(0, int(c.x()) - 30); x < std::min(img.width, int(c.x()) + 30); ++x)
          img.pixels[static_cast<size_t>(y) * img.width + x] = 150;
    }
    s.images.push_back(std::move(img));
    s.T_cam_target.push_back(pose_at(t));
    s.occluded.push_back(occluded);
  }
  return s;
}

// Largest distance of a detection's corners from the true projections of their ids.
double WorstCornerError(const PinholeCamera& cam, const Target& target, const Pose& T_cam_target,
                        const TargetDetection& d) {
  double worst = 0;
  for (size_t i = 0; i < d.ids.size(); ++i) {
    Eigen::Vector2d uv;
    EXPECT_TRUE(cam.Project(T_cam_target * target.Point(d.ids[i]), &uv));
    worst = std::max(worst, (d.uv[i] - uv).norm());
  }
  return worst;
}

TEST(CheckerboardTracker, GivesTheSameDetectionsAsFullDetectionOnEveryFrame) {
  const PinholeCamera cam({458.654, 457.296, 367.215, 248.375}, "radtan",
                          {-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05}, 752, 480);
  const auto board = std::make_shared<CheckerboardTarget>(6, 7, 0.07, 0.07);
  const Sequence seq = RenderSequence(cam, *board, 120);
  const CheckerboardDetector det(board);
  const auto tracker = det.CreateTracker();
  int both = 0, tracked = 0, only_tracked = 0, occluded_seen = 0, turned_seen = 0;
  for (size_t k = 0; k < seq.images.size(); ++k) {
    const TargetDetection full = det.Detect(seq.images[k].view());
    const TargetDetection track = tracker->Next(seq.images[k].view(), static_cast<int64_t>(k) * 50'000'000);
    if (seq.occluded[k]) {
      EXPECT_FALSE(full.accepted) << "frame " << k << " is partly occluded";
      EXPECT_FALSE(track.accepted) << "frame " << k << " is partly occluded";
      ++occluded_seen;
      continue;
    }
    // Ids follow the physical corners in every accepted frame, before and after the half turn.
    if (full.accepted) EXPECT_LT(WorstCornerError(cam, *board, seq.T_cam_target[k], full), 0.5) << "frame " << k;
    if (track.accepted) EXPECT_LT(WorstCornerError(cam, *board, seq.T_cam_target[k], track), 0.5) << "frame " << k;
    if (full.accepted) {
      // Every frame found by full detection is found by tracking, with the same ids and corners.
      ASSERT_TRUE(track.accepted) << "frame " << k << ": " << track.reason;
      ASSERT_EQ(full.ids, track.ids) << "frame " << k;
      for (size_t i = 0; i < full.uv.size(); ++i) EXPECT_LT((full.uv[i] - track.uv[i]).norm(), 0.02) << "frame " << k;
      ++both;
      turned_seen += k * 0.05 > 2.5 ? 1 : 0;
    } else if (track.accepted) {
      ++only_tracked;  // the board's outer squares cut by the image border: checked against the truth above
    }
    tracked += track.tracked ? 1 : 0;
  }
  std::printf("%d frames found by both, %d only by tracking, %d tracked, %d occluded\n", both, only_tracked, tracked,
              occluded_seen);
  EXPECT_GT(both, 60);
  EXPECT_GT(turned_seen, 20) << "the board was found again after it came back turned";
  EXPECT_GT(tracked, both / 2) << "most frames were followed, not detected in full";
}

// A board that moves by exactly one square between two frames looks the same inside: tracking
// would carry the ids over onto the neighbouring corners. The square colours (the parity of every
// square flips) catch it, and the frame is detected in full with the right ids.
TEST(CheckerboardTracker, KeepsItsIdsWhenTheBoardMovesByOneSquare) {
  const PinholeCamera cam({458.654, 457.296, 367.215, 248.375}, "radtan",
                          {-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05}, 752, 480);
  const auto board = std::make_shared<CheckerboardTarget>(6, 7, 0.07, 0.07);
  const Pose a = TargetFacingCamera(*board, Eigen::Vector3d(0.0, 0.0, 0.9), Eigen::Vector3d(0.1, -0.1, 0.05));
  // The target moved by one square along its x axis: its corner (r, c + 1) is where (r, c) was.
  const Pose b = a * Pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(-0.07, 0, 0));
  RenderOptions o;
  o.noise_sigma = 2.0;
  const RenderedImage ia = RenderTarget(cam, *board, a, o), ib = RenderTarget(cam, *board, b, o);
  const auto tracker = CheckerboardDetector(board).CreateTracker();
  const TargetDetection da = tracker->Next(ia.view(), 0);
  const TargetDetection db = tracker->Next(ib.view(), 50'000'000);
  ASSERT_TRUE(da.accepted && db.accepted) << da.reason << " / " << db.reason;
  EXPECT_FALSE(db.tracked) << "the shifted board was detected in full";
  EXPECT_LT(WorstCornerError(cam, *board, a, da), 0.5);
  EXPECT_LT(WorstCornerError(cam, *board, b, db), 0.5);
}

// An independent second path for the tracker, on real pixels: OpenCV's photograph of a 9x6 board
// (left01) moved through a 40-frame video by OpenCV's perspective warps, turning through half a
// turn while it moves, with motion blur as the mean of four warps over the exposure. The truth of
// each id is the warp of its corner in the photograph.
TEST(CheckerboardTracker, FollowsARealBoardWarpedThroughAVideo) {
  const cv::Mat photo = Load("checkerboard/opencv_left01.jpg");
  SKIP_WITHOUT_IMAGES(photo);
  cv::Mat grey;
  if (photo.channels() == 3) cv::cvtColor(photo, grey, cv::COLOR_BGR2GRAY);
  else grey = photo;
  const auto board = std::make_shared<CheckerboardTarget>(6, 9, 0.025, 0.025);
  const CheckerboardDetector det(board);
  const TargetDetection original = det.Detect(ViewOf(grey));
  ASSERT_TRUE(original.accepted) << original.reason;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& uv : original.uv) mean += uv;
  mean /= original.uv.size();
  // Frame k at time t = k: the board's centre moved to the image centre and along a small circle,
  // turned by 4.5 deg per frame (a half turn over the video), scaled to 80 %.
  auto warp = [&](double t) {
    const double a = M_PI * t / 40, s = 0.8;
    const Eigen::Vector2d to(320 + 25 * std::sin(0.2 * t), 240 + 20 * std::cos(0.15 * t));
    cv::Matx33d H(s * std::cos(a), -s * std::sin(a), 0, s * std::sin(a), s * std::cos(a), 0, 0, 0, 1);
    const cv::Vec3d m = H * cv::Vec3d(mean.x(), mean.y(), 1);
    H(0, 2) = to.x() - m[0];
    H(1, 2) = to.y() - m[1];
    return H;
  };
  const auto tracker = det.CreateTracker();
  int both = 0, tracked = 0;
  for (int k = 0; k < 40; ++k) {
    cv::Mat sum = cv::Mat::zeros(grey.size(), CV_32F), one;
    for (int j = 0; j < 4; ++j) {
      cv::warpPerspective(grey, one, warp(k + 0.3 * ((j + 0.5) / 4 - 0.5)), grey.size(), cv::INTER_LINEAR,
                          cv::BORDER_CONSTANT, cv::Scalar(128));
      cv::accumulate(one, sum);
    }
    cv::Mat frame;
    sum.convertTo(frame, CV_8U, 0.25);
    const cv::Matx33d H = warp(k);
    auto worst = [&](const TargetDetection& d) {
      double w = 0;
      for (size_t i = 0; i < d.ids.size(); ++i) {
        const Eigen::Vector2d& p = original.uv[static_cast<size_t>(d.ids[i])];
        const cv::Vec3d q = H * cv::Vec3d(p.x(), p.y(), 1);
        w = std::max(w, (d.uv[i] - Eigen::Vector2d(q[0] / q[2], q[1] / q[2])).norm());
      }
      return w;
    };
    const TargetDetection full = det.Detect(ViewOf(frame));
    const TargetDetection track = tracker->Next(ViewOf(frame), static_cast<int64_t>(k) * 50'000'000);
    if (full.accepted) EXPECT_LT(worst(full), 0.3) << "frame " << k << " (full)";
    if (track.accepted) EXPECT_LT(worst(track), 0.3) << "frame " << k << " (tracked)";
    EXPECT_EQ(full.accepted, track.accepted) << "frame " << k << ": " << full.reason << " / " << track.reason;
    if (full.accepted && track.accepted) {
      ASSERT_EQ(full.ids, track.ids) << "frame " << k;
      for (size_t i = 0; i < full.uv.size(); ++i) EXPECT_LT((full.uv[i] - track.uv[i]).norm(), 0.05) << "frame " << k;
      ++both;
    }
    tracked += track.tracked ? 1 : 0;
  }
  std::printf("warped photograph: %d of 40 frames found by both, %d tracked\n", both, tracked);
  EXPECT_GE(both, 36);
  EXPECT_GT(tracked, both / 2);
}

}  // namespace
}  // namespace vical
