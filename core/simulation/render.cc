#include "core/simulation/render.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "core/geometry/so3.h"
#include "core/util/error.h"

namespace vical {

void RenderOptions::Check() const {
  if (supersampling < 1) VICAL_THROW("render: supersampling must be at least 1");
  if (blur_sigma_px < 0 || noise_sigma < 0) VICAL_THROW("render: blur and noise must not be negative");
}

ImageView RenderedImage::view() const {
  ImageView v;
  v.width = width;
  v.height = height;
  v.stride = static_cast<size_t>(width);
  v.data = pixels.data();
  return v;
}

namespace {

void GaussianBlur(std::vector<double>* img, int w, int h, double sigma) {
  const int r = static_cast<int>(std::ceil(3 * sigma));
  std::vector<double> k(2 * r + 1);
  double sum = 0;
  for (int i = -r; i <= r; ++i) sum += k[i + r] = std::exp(-0.5 * i * i / (sigma * sigma));
  for (double& v : k) v /= sum;
  std::vector<double> tmp(img->size());
  auto at = [&](const std::vector<double>& a, int x, int y) {
    return a[static_cast<size_t>(std::clamp(y, 0, h - 1)) * w + std::clamp(x, 0, w - 1)];
  };
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double s = 0;
      for (int i = -r; i <= r; ++i) s += k[i + r] * at(*img, x + i, y);
      tmp[static_cast<size_t>(y) * w + x] = s;
    }
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double s = 0;
      for (int i = -r; i <= r; ++i) s += k[i + r] * at(tmp, x, y + i);
      (*img)[static_cast<size_t>(y) * w + x] = s;
    }
}

}  // namespace

PixelRays ComputePixelRays(const CameraModel& camera) {
  PixelRays p;
  p.width = camera.width();
  p.height = camera.height();
  const int W = p.width + 1, H = p.height + 1;
  p.rays.resize(static_cast<size_t>(W) * H);
  p.ok.resize(p.rays.size());
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const size_t i = static_cast<size_t>(y) * W + x;
      p.ok[i] = camera.Unproject(Eigen::Vector2d(x - 0.5, y - 0.5), &p.rays[i]);
    }
  return p;
}

Pose TargetFacingCamera(const Target& target, const Eigen::Vector3d& centre_cam, const Eigen::Vector3d& tilt) {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (int i = 0; i < target.num_points(); ++i) centre += target.Point(i);
  centre /= target.num_points();
  // Rx(180 deg): the target's +z axis towards the camera, its y axis up in the image.
  const Eigen::Matrix3d R = ExpSO3<double>(tilt) * Eigen::Vector3d(1, -1, -1).asDiagonal().toDenseMatrix();
  return Pose(R, centre_cam - R * centre);
}

RenderedImage RenderTarget(const CameraModel& camera, const Target& target, const Pose& T_cam_target,
                           const RenderOptions& o) {
  return RenderTarget(ComputePixelRays(camera), target, T_cam_target, o);
}

RenderedImage RenderTarget(const PixelRays& pixel_rays, const Target& target, const Pose& T_cam_target,
                           const RenderOptions& o) {
  return RenderTargetDuringExposure(pixel_rays, target, {T_cam_target}, o);
}

RenderedImage RenderTargetDuringExposure(const PixelRays& pixel_rays, const Target& target,
                                         const std::vector<Pose>& T_cam_target_over_exposure, const RenderOptions& o) {
  o.Check();
  if (T_cam_target_over_exposure.empty()) VICAL_THROW("render: no pose to render");
  if (target.Reflectance(0, 0) < 0) VICAL_THROW("render: target '" << target.name() << "' cannot be rendered");
  const int w = pixel_rays.width, h = pixel_rays.height, W = w + 1;
  const auto& rays = pixel_rays.rays;
  const auto& ok = pixel_rays.ok;
  std::vector<Pose> T_target_cam;
  for (const Pose& T : T_cam_target_over_exposure) T_target_cam.push_back(T.Inverse());
  const int poses = static_cast<int>(T_target_cam.size());
  const int n = o.supersampling;
  std::vector<double> img(static_cast<size_t>(w) * h, o.background);
  // The lattice rule's multiplier: the odd number nearest 0.618 n^2 that shares no factor with n^2.
  size_t scramble = 1;
  {
    const size_t nn = static_cast<size_t>(n * n);
    auto gcd = [](size_t p, size_t q) {
      while (q) p %= q, std::swap(p, q);
      return p;
    };
    for (size_t k = static_cast<size_t>(0.618 * nn); k > 0 && nn > 1; --k)
      if (gcd(k, nn) == 1) {
        scramble = k;
        break;
      }
  }
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const size_t i00 = static_cast<size_t>(y) * W + x, i10 = i00 + 1, i01 = i00 + W, i11 = i01 + 1;
      if (!(ok[i00] && ok[i10] && ok[i01] && ok[i11])) continue;
      double sum = 0;
      int hits = 0;
      for (int b = 0; b < n; ++b)
        for (int a = 0; a < n; ++a) {
          const double fx = (a + 0.5) / n, fy = (b + 0.5) / n;
          const Eigen::Vector3d ray_cam = (1 - fx) * (1 - fy) * rays[i00] + fx * (1 - fy) * rays[i10] +
                                          (1 - fx) * fy * rays[i01] + fx * fy * rays[i11];
          // The pose this sample sees: each of the n^2 samples one instant (stratified over the
          // exposure), the instant scrambled against the sample's place in the pixel by a lattice
          // rule (sample s sees instant k s mod n^2, k coprime to n^2 near 0.618 n^2), and offset
          // per pixel. In sample order instead, a pixel's top rows saw the exposure's start and
          // its bottom rows its end: with 2 px of motion blur the image was 12.6 grey levels RMS
          // from the time integral (plugins/camera_errors/direct/direct_test.cc).
          const size_t s = static_cast<size_t>(b * n + a);
          const Pose& T = T_target_cam[(s * scramble % static_cast<size_t>(n * n) + 7 * x + 13 * y) % poses];
          const Eigen::Vector3d& origin = T.t;  // camera centre in the target frame
          const Eigen::Vector3d d = T.R * ray_cam;
          if (std::abs(d.z()) < 1e-12) continue;
          const double t = -origin.z() / d.z();  // intersection with the plane z = 0
          if (t <= 0) continue;
          const Eigen::Vector3d p = origin + t * d;
          sum += o.black + (o.white - o.black) * target.Reflectance(p.x(), p.y());
          ++hits;
        }
      if (hits > 0) img[static_cast<size_t>(y) * w + x] = (sum + (n * n - hits) * o.background) / (n * n);
    }
  if (o.blur_sigma_px > 0) GaussianBlur(&img, w, h, o.blur_sigma_px);
  if (o.light_gradient_x != 0 || o.light_gradient_y != 0 || o.vignetting != 0) {
    const double half_diagonal_sq = 0.25 * (double(w) * w + double(h) * h);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const double du = x - 0.5 * w, dv = y - 0.5 * h;
        img[static_cast<size_t>(y) * w + x] *= (1 + o.light_gradient_x * du / w + o.light_gradient_y * dv / h) *
                                              (1 - o.vignetting * (du * du + dv * dv) / half_diagonal_sq);
      }
  }
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  RenderedImage out;
  out.width = w;
  out.height = h;
  out.pixels.resize(img.size());
  for (size_t i = 0; i < img.size(); ++i)
    out.pixels[i] = static_cast<uint8_t>(std::clamp(std::lround(img[i] + o.noise_sigma * noise(rng)), 0L, 255L));
  return out;
}

}  // namespace vical
