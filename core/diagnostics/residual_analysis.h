#pragma once
// Residual analysis of a fitted model, per sensor and axis: size against the noise model, whiteness
// (autocorrelation, Ljung-Box, spectrum), correlation with physical signals, outliers; and the
// causes that are not model extensions (a noise model that is too optimistic or too pessimistic, a
// pose spline with too few knots, outliers).
//
// Whitened residuals are used throughout (residual / sigma of the noise model): with a correct
// noise model they have unit variance where the model cannot absorb noise. The pose spline absorbs
// part of the IMU noise below its bandwidth, so the residual spectrum of a correct model is below 1
// at low frequency and 1 above the spline's bandwidth; that upper band is where the noise level is
// checked.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/estimator/calibration_problem.h"

namespace vical {

struct SignalCorrelation {
  std::string signal;  // "angular rate", "angular acceleration", "centripetal", "specific force", ...
  int regressors = 0;
  double r2 = 0;       // fraction of the residual variance a linear fit on the signal explains
  double log10_p = 0;  // of the F test of that fit (no relation: r2 ~ regressors / n)
};

struct SpectrumBand {
  double f_lo_hz = 0, f_hi_hz = 0;
  double power = 0;  // mean power of the whitened residual in the band (white unit variance: 1)
};

struct AxisResiduals {
  std::string sensor;  // "gyroscope", "accelerometer", "reprojection"
  std::string axis;    // "x", "y", "z" or "u", "v"
  long n = 0;
  double rms = 0;             // physical units
  double normalized_rms = 0;  // whitened
  double lag1_autocorrelation = 0;
  double ljung_box = 0;  // over lags 1..ljung_box_lags (uniformly sampled sensors only)
  int ljung_box_lags = 0;
  double ljung_box_log10_p = 0;
  std::vector<SpectrumBand> spectrum;   // IMU only
  double high_band_power = NAN;         // mean power above 3/4 of the Nyquist frequency
  long outliers = 0;                    // |whitened| > 5
  std::vector<SignalCorrelation> correlations;
};

// A finding that is not a model extension.
struct ResidualFinding {
  std::string cause;   // "noise-model-optimistic", "noise-model-pessimistic", "pose-spline-knots", "outliers"
  std::string sensor;
  std::string detail;  // a sentence for people
};

struct ResidualAnalysis {
  std::vector<AxisResiduals> axes;
  std::vector<ResidualFinding> findings;
  // Time series for plots, every sample (the plots decimate them for drawing): time [s] from the
  // first sample, measured and predicted signal, whitened residual, per axis; `sigma` is the noise
  // model's per-sample standard deviation (residual = sigma * whitened, physical units).
  struct Series {
    std::string sensor;
    double sigma = 1;
    std::vector<double> t_s;
    std::vector<Eigen::Vector3d> measured, predicted, whitened;
  };
  std::vector<Series> series;
  const AxisResiduals* Find(const std::string& sensor, const std::string& axis) const;
};

// Welch's power spectral density of x: Hann-windowed segments of L samples overlapping by half,
// each segment's mean removed; bins f = 0..L/2, |X_f|^2 / sum(w^2) averaged over the segments
// (bin 0 left at zero). Empty if x has fewer than L samples. By FFT where L is a power of 2.
std::vector<double> WelchPsd(const std::vector<double>& x, int L);

struct ResidualAnalysisOptions {
  int ljung_box_lags = 20;
  int spectrum_segment = 512;  // Welch segment length (samples)
  int spectrum_bands = 8;      // log-spaced bands from the lowest resolvable frequency to Nyquist
  double outlier_z = 5.0;
  double noise_ratio_high = 1.5;  // high-band power above this: noise model too optimistic
  double noise_ratio_low = 0.5;   // below this: too pessimistic
  void Check() const;
};

// Residuals of every measurement factor at the problem's current estimate. `imu` holds the measured
// samples (factors keep whitened residuals r = (predicted - measured) / sigma).
ResidualAnalysis AnalyzeResiduals(const CalibrationProblem& problem, const ImuStream& imu,
                                  const ResidualAnalysisOptions& options = {});

}  // namespace vical
