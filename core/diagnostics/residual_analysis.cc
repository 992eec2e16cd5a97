#include "core/diagnostics/residual_analysis.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <complex>
#include <map>
#include <sstream>
#include <unordered_map>

#include "core/diagnostics/statistics.h"
#include "core/solver/solver.h"
#include "core/util/error.h"
#include "core/util/time.h"

namespace vical {

void ResidualAnalysisOptions::Check() const {
  if (ljung_box_lags < 1) VICAL_THROW("ljung_box_lags must be at least 1");
  if (spectrum_segment < 16) VICAL_THROW("spectrum_segment must be at least 16");
  if (spectrum_bands < 1) VICAL_THROW("spectrum_bands must be at least 1");
  if (!(outlier_z > 0)) VICAL_THROW("outlier_z must be positive");
  if (!(noise_ratio_low > 0 && noise_ratio_high > noise_ratio_low)) VICAL_THROW("noise ratios must be 0 < low < high");
}

const AxisResiduals* ResidualAnalysis::Find(const std::string& sensor, const std::string& axis) const {
  for (const auto& a : axes)
    if (a.sensor == sensor && a.axis == axis) return &a;
  return nullptr;
}

// In-place radix-2 FFT, X_f = sum_i x_i e^{-2 pi i f i / L}; L a power of 2, `tw` the L/2 twiddles.
static void Fft(std::vector<std::complex<double>>* data, const std::vector<std::complex<double>>& tw) {
  std::vector<std::complex<double>>& a = *data;
  const int L = static_cast<int>(a.size());
  for (int i = 1, j = 0; i < L; ++i) {  // bit reversal
    int bit = L >> 1;
    for (; j & bit; bit >>= 1) j ^= bit;
    j ^= bit;
    if (i < j) std::swap(a[i], a[j]);
  }
  for (int len = 2; len <= L; len <<= 1) {
    const int step = L / len;
    for (int i = 0; i < L; i += len)
      for (int k = 0; k < len / 2; ++k) {
        const std::complex<double> v = a[i + k + len / 2] * tw[k * step];
        a[i + k + len / 2] = a[i + k] - v;
        a[i + k] += v;
      }
  }
}

std::vector<double> WelchPsd(const std::vector<double>& x, int L) {
  if (static_cast<int>(x.size()) < L) return {};
  std::vector<double> w(L);
  double w2 = 0;
  for (int i = 0; i < L; ++i) {
    w[i] = 0.5 - 0.5 * std::cos(2 * M_PI * i / L);
    w2 += w[i] * w[i];
  }
  const int nf = L / 2 + 1;
  std::vector<double> psd(nf, 0.0);
  // An FFT per segment where L is a power of 2 (the default 512), else a plain DFT.
  const bool radix2 = (L & (L - 1)) == 0;
  std::vector<std::complex<double>> tw(L);
  for (int k = 0; k < L; ++k) tw[k] = std::polar(1.0, -2 * M_PI * k / L);
  int segments = 0;
  std::vector<double> seg(L);
  std::vector<std::complex<double>> spectrum(L);
  for (size_t start = 0; start + L <= x.size(); start += L / 2) {
    double mean = 0;
    for (int i = 0; i < L; ++i) mean += x[start + i];
    mean /= L;
    for (int i = 0; i < L; ++i) seg[i] = (x[start + i] - mean) * w[i];
    if (radix2) {
      for (int i = 0; i < L; ++i) spectrum[i] = seg[i];
      Fft(&spectrum, tw);
      for (int f = 1; f < nf; ++f) psd[f] += std::norm(spectrum[f]) / w2;
    } else {
      for (int f = 1; f < nf; ++f) {
        std::complex<double> X = 0;
        for (int i = 0; i < L; ++i) X += seg[i] * tw[(static_cast<long>(f) * i) % L];
        psd[f] += std::norm(X) / w2;
      }
    }
    ++segments;
  }
  for (double& p : psd) p /= std::max(1, segments);
  return psd;
}

namespace {

// Upper tail of the F distribution via the chi-square approximation for large denominators
// (n is thousands of samples here): p * F ~ chi2_p.
SignalCorrelation Correlate(const std::string& name, const Eigen::VectorXd& y, const Eigen::MatrixXd& X) {
  SignalCorrelation c;
  c.signal = name;
  c.regressors = static_cast<int>(X.cols());
  const long n = y.size();
  if (n <= X.cols() + 2) return c;
  Eigen::MatrixXd A(n, X.cols() + 1);
  A.col(0).setOnes();
  A.rightCols(X.cols()) = X;
  // Scale columns for conditioning.
  Eigen::VectorXd scale = A.colwise().norm().transpose();
  for (int j = 0; j < A.cols(); ++j)
    if (scale[j] > 0) A.col(j) /= scale[j];
  const Eigen::VectorXd beta = (A.transpose() * A).ldlt().solve(A.transpose() * y);
  const double ss_res = (y - A * beta).squaredNorm();
  const double ss_tot = (y.array() - y.mean()).matrix().squaredNorm();
  if (ss_tot <= 0) return c;
  c.r2 = std::clamp(1.0 - ss_res / ss_tot, 0.0, 1.0);
  const double F = (c.r2 / c.regressors) / std::max(1e-300, (1.0 - c.r2) / (n - c.regressors - 1));
  c.log10_p = Log10ChiSquareSurvival(F * c.regressors, c.regressors);
  return c;
}

// Welch power spectrum of a uniformly sampled series (Hann window, 50 % overlap), normalised so that
// white noise of variance s^2 has power s^2 at every frequency; bin f is at f * fs / L.
// Mean PSD over [f_lo, f_hi) (the last band includes Nyquist).
double BandPower(const std::vector<double>& psd, double fs, int L, double f_lo, double f_hi, bool last) {
  double s = 0;
  int n = 0;
  for (size_t f = 1; f < psd.size(); ++f) {
    const double hz = f * fs / L;
    if (hz >= f_lo && (hz < f_hi || (last && hz <= f_hi))) s += psd[f], ++n;
  }
  return n ? s / n : NAN;
}

std::vector<SpectrumBand> LogBands(const std::vector<double>& psd, double fs, int L, int bands) {
  std::vector<SpectrumBand> out;
  if (psd.empty()) return out;
  const double f_min = fs / L, f_max = fs / 2;
  for (int b = 0; b < bands; ++b) {
    SpectrumBand band;
    band.f_lo_hz = f_min * std::pow(f_max / f_min, static_cast<double>(b) / bands);
    band.f_hi_hz = f_min * std::pow(f_max / f_min, static_cast<double>(b + 1) / bands);
    band.power = BandPower(psd, fs, L, band.f_lo_hz, band.f_hi_hz, b == bands - 1);
    out.push_back(band);
  }
  return out;
}

struct Stream {
  std::vector<int64_t> t_ns;
  std::vector<Eigen::Vector3d> r;  // whitened
  double sigma = 1;
};

void Whiteness(const std::vector<double>& z, int lags, AxisResiduals* a) {
  const long n = static_cast<long>(z.size());
  if (n < 3 * lags) return;
  double mean = 0;
  for (double v : z) mean += v;
  mean /= n;
  double c0 = 0;
  for (double v : z) c0 += (v - mean) * (v - mean);
  if (c0 <= 0) return;
  double q = 0;
  for (int k = 1; k <= lags; ++k) {
    double ck = 0;
    for (long i = k; i < n; ++i) ck += (z[i] - mean) * (z[i - k] - mean);
    const double rho = ck / c0;
    if (k == 1) a->lag1_autocorrelation = rho;
    q += rho * rho / (n - k);
  }
  a->ljung_box = n * (n + 2.0) * q;
  a->ljung_box_lags = lags;
  a->ljung_box_log10_p = Log10ChiSquareSurvival(a->ljung_box, lags);
}

}  // namespace

ResidualAnalysis AnalyzeResiduals(const CalibrationProblem& problem, const ImuStream& imu,
                                  const ResidualAnalysisOptions& options) {
  options.Check();
  const EstimatorGraph& graph = problem.graph();
  const auto residuals = EvaluateResiduals(graph);
  ResidualAnalysis out;
  std::map<std::string, Stream> imu_streams;
  std::vector<double> reproj[2];
  double reproj_sigma = 1;
  for (size_t i = 0; i < graph.factors().size(); ++i) {
    const Factor& f = graph.factors()[i];
    if (f.kind == "gyroscope" || f.kind == "accelerometer") {
      Stream& s = imu_streams[f.kind];
      s.sigma = f.sigma;
      s.t_ns.push_back(f.t_ns);
      s.r.emplace_back(residuals[i][0], residuals[i][1], residuals[i][2]);
    } else if (f.kind == "reprojection") {
      reproj_sigma = f.sigma;
      for (size_t m = 0; m + 1 < residuals[i].size(); m += 2) {
        reproj[0].push_back(residuals[i][m]);
        reproj[1].push_back(residuals[i][m + 1]);
      }
    }
  }
  std::unordered_map<int64_t, const ImuSample*> by_time;
  for (const ImuSample& s : imu.samples) by_time[s.t_ns] = &s;
  const PoseSpline& pose = problem.pose();
  const Eigen::Vector3d g = problem.gravity_target();
  const char* axis_names[3] = {"x", "y", "z"};

  for (auto& [kind, s] : imu_streams) {
    // Time order (factors are added in sample order, but do not rely on it).
    std::vector<size_t> order(s.t_ns.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    const std::vector<int64_t>& t_ns = s.t_ns;  // (a structured binding cannot be captured before clang 16)
    std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return t_ns[a] < t_ns[b]; });
    const size_t n = order.size();
    if (n < 10) continue;
    const double fs = (n - 1) / NsToSeconds(s.t_ns[order.back()] - s.t_ns[order.front()]);
    // Physical signals at each sample from the fitted trajectory.
    Eigen::MatrixXd W(n, 3), Wd(n, 3), C(n, 6), F(n, 3), Fd(n, 3);
    std::vector<double> z[3];
    ResidualAnalysis::Series series;
    series.sensor = kind;
    series.sigma = s.sigma;
    for (size_t j = 0; j < n; ++j) {
      const size_t i = order[j];
      const double t = pose.RelativeSeconds(s.t_ns[i]);
      const Eigen::Vector3d w = pose.omega_imu(t), wd = pose.omega_dot_imu(t);
      const Eigen::Matrix3d R = pose.T_target_imu(t).R;
      const Eigen::Vector3d f = R.transpose() * (pose.accel_target(t) - g);
      W.row(j) = w.transpose();
      Wd.row(j) = wd.transpose();
      C.row(j) << w.x() * w.x(), w.y() * w.y(), w.z() * w.z(), w.x() * w.y(), w.x() * w.z(), w.y() * w.z();
      F.row(j) = f.transpose();
      for (int a = 0; a < 3; ++a) z[a].push_back(s.r[i][a]);
      const auto it = by_time.find(s.t_ns[i]);
      const Eigen::Vector3d measured =
          it == by_time.end() ? Eigen::Vector3d::Constant(NAN) : (kind == "gyroscope" ? it->second->gyro : it->second->accel);
      series.t_s.push_back(NsToSeconds(s.t_ns[i] - s.t_ns[order.front()]));
      series.measured.push_back(measured);
      series.predicted.push_back(measured + s.sigma * s.r[i]);
      series.whitened.push_back(s.r[i]);
    }
    // Rate of change of the specific force, by differences between neighbouring samples.
    for (size_t j = 0; j < n; ++j) {
      const size_t a = j == 0 ? 0 : j - 1, b = j + 1 == n ? n - 1 : j + 1;
      const double dt = NsToSeconds(s.t_ns[order[b]] - s.t_ns[order[a]]);
      Fd.row(j) = dt > 0 ? Eigen::RowVector3d((F.row(b) - F.row(a)) / dt) : Eigen::RowVector3d::Zero();
    }
    out.series.push_back(std::move(series));
    for (int a = 0; a < 3; ++a) {
      AxisResiduals ax;
      ax.sensor = kind;
      ax.axis = axis_names[a];
      ax.n = static_cast<long>(n);
      double ss = 0;
      for (double v : z[a]) {
        ss += v * v;
        if (std::abs(v) > options.outlier_z) ++ax.outliers;
      }
      ax.normalized_rms = std::sqrt(ss / n);
      ax.rms = ax.normalized_rms * s.sigma;
      Whiteness(z[a], options.ljung_box_lags, &ax);
      const int L = options.spectrum_segment;
      const std::vector<double> psd = WelchPsd(z[a], L);
      ax.spectrum = LogBands(psd, fs, L, options.spectrum_bands);
      if (!psd.empty()) ax.high_band_power = BandPower(psd, fs, L, 0.375 * fs, 0.5 * fs, true);
      const Eigen::Map<const Eigen::VectorXd> y(z[a].data(), static_cast<long>(n));
      ax.correlations.push_back(Correlate("angular rate", y, W));
      ax.correlations.push_back(Correlate("angular acceleration", y, Wd));
      ax.correlations.push_back(Correlate("centripetal", y, C));
      ax.correlations.push_back(Correlate("specific force", y, F));
      ax.correlations.push_back(Correlate(kind == "gyroscope" ? "measurement rate (angular acceleration)"
                                                              : "measurement rate (specific force rate)",
                                          y, kind == "gyroscope" ? Wd : Fd));
      out.axes.push_back(std::move(ax));
    }
  }
  for (int a = 0; a < 2; ++a) {
    if (reproj[a].empty()) continue;
    AxisResiduals ax;
    ax.sensor = "reprojection";
    ax.axis = a == 0 ? "u" : "v";
    ax.n = static_cast<long>(reproj[a].size());
    double ss = 0;
    for (double v : reproj[a]) {
      ss += v * v;
      if (std::abs(v) > options.outlier_z) ++ax.outliers;
    }
    ax.normalized_rms = std::sqrt(ss / ax.n);
    ax.rms = ax.normalized_rms * reproj_sigma;
    out.axes.push_back(std::move(ax));
  }

  // Findings that are not model extensions.
  std::map<std::string, std::vector<const AxisResiduals*>> by_sensor;
  for (const auto& a : out.axes) by_sensor[a.sensor].push_back(&a);
  for (const auto& [sensor, axes] : by_sensor) {
    long outliers = 0, n = 0;
    double high = 0;
    int nh = 0;
    for (const auto* a : axes) {
      outliers += a->outliers;
      n += a->n;
      if (std::isfinite(a->high_band_power)) high += a->high_band_power, ++nh;
    }
    // A Gaussian exceeds 5 sigma with probability 5.7e-7.
    const double expected = n * std::erfc(options.outlier_z / std::sqrt(2.0));
    if (outliers > std::max(3.0, 10 * expected)) {
      std::ostringstream d;
      d << outliers << " of " << n << " " << sensor << " residual components exceed " << options.outlier_z
        << " sigma (a Gaussian noise model expects " << expected << "): outliers; consider a robust loss or rejecting them";
      out.findings.push_back({"outliers", sensor, d.str()});
    }
    if (sensor == "reprojection") {
      // The frame poses absorb a few of each frame's 2N coordinates, so a correct pixel sigma gives a
      // normalised RMS just below 1.
      double ss = 0;
      for (const auto* a : axes) ss += a->normalized_rms * a->normalized_rms * a->n;
      high = ss / std::max(1L, n);
      nh = 1;
    }
    if (nh > 0) {
      if (sensor != "reprojection") high /= nh;
      std::ostringstream d;
      if (high > options.noise_ratio_high) {
        d << (sensor == "reprojection" ? "the whitened corner residual has mean power "
                                        : "above the pose spline's bandwidth the whitened " + sensor + " residual has power ")
          << high << " (a correct noise model gives 1): the noise model is too optimistic (the noise is larger by a factor "
          << std::sqrt(high) << ")" << (sensor == "reprojection" ? "" : ", or the motion has content the pose spline cannot follow (more knots)");
        out.findings.push_back({"noise-model-optimistic", sensor, d.str()});
      } else if (high < options.noise_ratio_low) {
        d << (sensor == "reprojection" ? "the whitened corner residual has mean power "
                                        : "above the pose spline's bandwidth the whitened " + sensor + " residual has power ")
          << high << " (a correct noise model gives 1): the noise model is too pessimistic (the noise is smaller by a factor "
          << std::sqrt(high) << "); the reported sigmas are then too large";
        out.findings.push_back({"noise-model-pessimistic", sensor, d.str()});
      }
    }
  }
  return out;
}

}  // namespace vical
