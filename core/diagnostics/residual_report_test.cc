// The residual plots as data (ResidualPlots): the figures discovery writes as SVG and the workbench
// and the HTML report draw. Checked on whitened residuals drawn from a unit Gaussian, whose
// histogram must follow the plotted Gaussian within its counting error.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <random>
#include <set>

#include "core/diagnostics/residual_report.h"
#include "tests/support/temp_dir.h"

namespace vical {
namespace {

ResidualAnalysis GaussianAnalysis(int n) {
  ResidualAnalysis a;
  ResidualAnalysis::Series s;
  s.sensor = "gyroscope";
  std::mt19937 rng(7);
  std::normal_distribution<double> unit(0.0, 1.0);
  for (int i = 0; i < n; ++i) {
    s.t_s.push_back(i * 0.005);
    s.measured.push_back(Eigen::Vector3d(std::sin(i * 0.01), 0.1, -0.2));
    s.predicted.push_back(s.measured.back());
    s.whitened.push_back(Eigen::Vector3d(unit(rng), unit(rng), unit(rng)));
  }
  a.series.push_back(s);
  for (const char* axis : {"x", "y", "z"}) {
    AxisResiduals ax;
    ax.sensor = "gyroscope";
    ax.axis = axis;
    ax.spectrum = {{0.5, 1.0, 1.02}, {1.0, 2.0, 0.97}, {2.0, 4.0, 1.01}};
    a.axes.push_back(ax);
  }
  return a;
}

TEST(ResidualPlots, AreTheFiguresOfEachSensorWithCaptions) {
  const std::vector<Plot> plots = ResidualPlots(GaussianAnalysis(2000));
  std::set<std::string> names;
  for (const Plot& p : plots) {
    names.insert(p.name);
    EXPECT_FALSE(p.caption.empty()) << p.name;
    EXPECT_FALSE(p.options.title.empty()) << p.name;
    for (const PlotSeries& s : p.series) EXPECT_EQ(s.x.size(), s.y.size()) << p.name << " " << s.label;
  }
  // The residual over time is decimated (20000 samples, at most 2000 points drawn) keeping each
  // bucket's extremes: the largest |residual| is drawn.
  const ResidualAnalysis a = GaussianAnalysis(20000);
  double largest = 0, drawn = 0;
  for (const auto& r : a.series[0].whitened) largest = std::max(largest, std::abs(r.x()));
  for (const Plot& p : ResidualPlots(a))
    if (p.name == "gyroscope-residual-x") {
      EXPECT_LE(p.series[1].y.size(), 2000u);
      for (double v : p.series[1].y) drawn = std::max(drawn, std::abs(v));
    }
  EXPECT_EQ(drawn, largest);
  EXPECT_EQ(names, (std::set<std::string>{"gyroscope-residual-x", "gyroscope-residual-y", "gyroscope-residual-z",
                                          "gyroscope-predicted-vs-measured", "gyroscope-histogram",
                                          "gyroscope-spectrum"}));
  for (const Plot& p : plots)
    if (p.name == "gyroscope-predicted-vs-measured")
      for (const PlotSeries& s : p.series) EXPECT_LE(s.x.back(), 10.0);  // the first 10 s only
}

TEST(ResidualPlots, HistogramOfUnitGaussianResidualsFollowsTheGaussianCurve) {
  const int n = 20000;  // 60000 residuals over 60 bins of width 1/6
  const std::vector<Plot> plots = ResidualPlots(GaussianAnalysis(n));
  const Plot* h = nullptr;
  for (const Plot& p : plots)
    if (p.name == "gyroscope-histogram") h = &p;
  ASSERT_NE(h, nullptr);
  ASSERT_EQ(h->series.size(), 2u);
  const PlotSeries& density = h->series[0];
  const PlotSeries& gauss = h->series[1];
  const double width = density.x[1] - density.x[0];
  double area = 0;
  for (size_t b = 0; b < density.x.size(); ++b) {
    area += density.y[b] * width;
    // A bin's count is Poisson: its density's sigma is sqrt(expected count) / (N width). 5 sigma
    // over 60 bins leaves a false alarm of about 3e-5.
    const double expected_count = gauss.y[b] * 3 * n * width;
    const double sigma_density = std::sqrt(std::max(expected_count, 1.0)) / (3 * n * width);
    EXPECT_NEAR(density.y[b], gauss.y[b], 5 * sigma_density) << "bin at " << density.x[b];
  }
  // All but the residuals beyond +-5 sigma are in the bins: a fraction 5.7e-7, 0.034 of the 60000
  // expected; three or more happen with probability 6e-6.
  EXPECT_LE(area, 1.0 + 1e-12);
  EXPECT_GE(area, 1.0 - 2.5 / (3 * n));
}

TEST(ResidualPlots, AreWrittenAsSvgFilesNamedByThePlots) {
  testing::TempDir tmp;
  const ResidualAnalysis a = GaussianAnalysis(500);
  WriteResidualPlots(a, tmp.path().string(), "start");
  for (const Plot& p : ResidualPlots(a))
    EXPECT_TRUE(std::filesystem::exists(tmp.path() / ("start-" + p.name + ".svg"))) << p.name;
}

}  // namespace
}  // namespace vical
