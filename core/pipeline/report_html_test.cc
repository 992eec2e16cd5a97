// The report's pieces without a browser: plots.json round trip and its errors, the SVG drawing
// (decimation keeps extremes, heat maps, bands), report.html of a folder (numbers as in the files,
// errors naming the file). The browser test (tests/browser) checks what Chromium shows.
#include "core/pipeline/report_html.h"

#include <gtest/gtest.h>

#include <fstream>
#include <regex>

#include "core/pipeline/plots_json.h"
#include "core/pipeline/report.h"
#include "core/util/error.h"
#include "tests/support/temp_dir.h"

namespace vical {
namespace {

std::vector<PlotSection> SomeSections() {
  Plot line{"gyroscope-residual-x", {}, {"a title", "time [s]", "rad/s"}, "a caption", std::nullopt};
  PlotSeries s;
  s.label = "residual <x>";
  s.color = "#d62728";
  s.x = {0, 0.005, 0.01, 0.015};
  s.y = {1e-3, NAN, -2.5e-3, 4.25e-4};
  PlotSeries band;
  band.style = SeriesStyle::kBand;
  band.x = {0, 0.015};
  band.y = {-3e-3, -3e-3};
  band.y_hi = {3e-3, 3e-3};
  line.series = {band, s};
  line.options.symmetric_y = true;
  Plot heat{"cam0-coverage", {}, {"heat", "u [px]", "v [px]"}, "corners per cell", Heatmap{}};
  heat.heatmap->cols = 3, heat.heatmap->rows = 2;
  heat.heatmap->values = {1, 2, NAN, 4, 5, 60};
  heat.heatmap->x1 = 48, heat.heatmap->y1 = 32;
  heat.heatmap->colour_max = 5;
  heat.heatmap->value_label = "corners";
  return {{"Gyroscope", "some text", {line}}, {"Coverage", "", {heat}}};
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST(PlotsJson, RoundTripKeepsEveryFieldToItsDigits) {
  testing::TempDir dir;
  const std::string path = (dir.path() / "plots.json").string();
  const std::vector<PlotSection> in = SomeSections();
  WritePlotsJson(in, path);
  const std::vector<PlotSection> out = ReadPlotsJson(path);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].title, "Gyroscope");
  EXPECT_EQ(out[0].text, "some text");
  const Plot& p = out[0].plots.at(0);
  EXPECT_EQ(p.name, in[0].plots[0].name);
  EXPECT_EQ(p.caption, "a caption");
  EXPECT_EQ(p.options.y_label, "rad/s");
  EXPECT_TRUE(p.options.symmetric_y);
  ASSERT_EQ(p.series.size(), 2u);
  EXPECT_EQ(p.series[0].style, SeriesStyle::kBand);
  EXPECT_EQ(p.series[0].y_hi, in[0].plots[0].series[0].y_hi);
  EXPECT_EQ(p.series[1].label, "residual <x>");
  EXPECT_EQ(p.series[1].color, "#d62728");
  EXPECT_EQ(p.series[1].x, in[0].plots[0].series[1].x);  // few digits: exact
  EXPECT_TRUE(std::isnan(p.series[1].y[1]));              // a gap stays a gap
  EXPECT_DOUBLE_EQ(p.series[1].y[3], 4.25e-4);
  const Plot& h = out[1].plots.at(0);
  ASSERT_TRUE(h.heatmap.has_value());
  EXPECT_EQ(h.heatmap->cols, 3);
  EXPECT_EQ(h.heatmap->rows, 2);
  EXPECT_EQ(h.heatmap->colour_max, 5);
  EXPECT_TRUE(std::isnan(h.heatmap->values[2]));
  EXPECT_EQ(h.heatmap->values[5], 60);
}

TEST(PlotsJson, DamagedFilesAreRefusedNamingTheKey) {
  testing::TempDir dir;
  const std::string path = (dir.path() / "plots.json").string();
  WritePlotsJson(SomeSections(), path);
  const std::string good = ReadAll(path);
  const std::vector<std::pair<std::pair<std::string, std::string>, std::string>> cases = {
      {{"\"style\": \"line\"", "\"style\": \"curly\""}, "/sections/0/plots/0/series/1/style"},
      {{"\"color\": \"#d62728\"", "\"color\": \"red\""}, "/sections/0/plots/0/series/1/color"},
      {{"\"cols\": 3", "\"cols\": 4"}, "/sections/1/plots/0/heatmap/values"},
      {{"\"format\": \"vical-plots\"", "\"format\": \"other\""}, "/format"},
      {{"\"height\": 320", "\"height\": 100000"}, "/sections/0/plots/0/width"},
  };
  for (const auto& [edit, pointer] : cases) {
    std::string text = good;
    const size_t at = text.find(edit.first);
    ASSERT_NE(at, std::string::npos) << edit.first;
    text.replace(at, edit.first.size(), edit.second);
    std::ofstream(path) << text;
    try {
      ReadPlotsJson(path);
      ADD_FAILURE() << "accepted " << edit.second;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(path + ": " + pointer), std::string::npos) << e.what();
    }
  }
}

TEST(SvgPlot, DecimationKeepsEveryBucketsExtremesInTimeOrder) {
  std::vector<double> x, y;
  for (int i = 0; i < 100000; ++i) {
    x.push_back(i * 1e-3);
    y.push_back(std::sin(i * 0.01));
  }
  y[12345] = 40, y[77777] = -30;  // single-sample spikes
  std::vector<double> xo, yo;
  EnvelopeDecimate(x, y, 500, &xo, &yo);
  EXPECT_LE(xo.size(), 1000u);
  EXPECT_EQ(*std::max_element(yo.begin(), yo.end()), 40);
  EXPECT_EQ(*std::min_element(yo.begin(), yo.end()), -30);
  EXPECT_TRUE(std::is_sorted(xo.begin(), xo.end()));
}

TEST(SvgPlot, DrawsEverySeriesKindAndTheHeatMapCells) {
  const std::vector<PlotSection> s = SomeSections();
  const std::string line = RenderSvg(s[0].plots[0]);
  EXPECT_NE(line.find("class=\"plot-area\""), std::string::npos);
  EXPECT_NE(line.find("<polygon"), std::string::npos);               // the band
  EXPECT_NE(line.find("residual &lt;x&gt;"), std::string::npos);     // labels escaped
  // The gap (NaN) lifts the pen: the path has two moves.
  const std::string d = line.substr(line.find("stroke=\"#d62728\""));
  EXPECT_EQ(std::count(d.begin(), d.begin() + d.find("\"/>"), 'M'), 2);
  const std::string heat = RenderSvg(s[1].plots[0]);
  // 6 cells and the 32-step colour bar; the NaN cell grey; the capped scale says so.
  size_t rects = 0;
  for (size_t at = heat.find("<rect"); at != std::string::npos; at = heat.find("<rect", at + 1)) ++rects;
  EXPECT_EQ(rects, 6u + 32u + 3u);  // cells, colour bar, background, clip box and axes box
  EXPECT_NE(heat.find("#dddddd"), std::string::npos);
  EXPECT_NE(heat.find("&gt;= 5"), std::string::npos);
}

TEST(SvgPlot, TicksFarFromZeroEndEvenBelowTheSpacingOfDoubles) {
  // A range of 0.1 at 1e15 (doubles there are 0.125 apart): ticks stepped by addition never ended.
  Plot p{"far", {}, {"far", "x", "y"}, "", std::nullopt};
  PlotSeries s;
  s.x = {1e15, 1e15 + 0.125, 1e15 + 0.25};
  s.y = {1, 2, 3};
  p.series = {s};
  EXPECT_NE(RenderSvg(p).find("</svg>"), std::string::npos);
}

CalibrationReport SomeCalibration() {
  CalibrationReport r;
  r.dataset = "/data/rig";
  r.camera = "cam0";
  r.imu_model = "basic";
  r.camera_error = "corner";
  r.effects = {"time-offset"};
  r.timeshift_cam_imu_s = -8.65612e-6;
  r.sigma_translation_m = {9.12e-5, 1e-4, 8.63e-5};
  r.sigma_rotation_rad = {5.68e-5, NAN, 5.94e-5};
  r.sigma_timeshift_s = 6.42e-6;
  r.parameters.push_back({"timeshift_cam_imu", Eigen::VectorXd::Constant(1, -8.65612e-6),
                          Eigen::VectorXd::Constant(1, 6.42e-6), "s"});
  r.residuals["reprojection"] = {1000, 2000, 0.5543, 0.4538, 0.9965};
  r.warnings = {"a <warning>"};
  r.plots = SomeSections();
  return r;
}

TEST(HtmlReport, ShowsTheNumbersOfItsFilesWithTheirPointers) {
  testing::TempDir dir;
  WriteCalibrationOutputs(SomeCalibration(), dir.path().string());
  const std::string html = ReadAll((dir.path() / "report.html").string());
  EXPECT_NE(html.find("data-source=\"results.json\""), std::string::npos);
  // The time offset in ms from the file's seconds, and a sigma the covariance could not give.
  EXPECT_NE(html.find("<span class=\"num\" data-json=\"/timeshift_cam_imu\" data-scale=\"1000\">-0.00865612</span>"),
            std::string::npos);
  EXPECT_NE(html.find("data-json=\"/sigma/T_cam_imu_rotation_rad/1\" data-scale=\"57.295779513082323\">n/a</span>"),
            std::string::npos);
  EXPECT_NE(html.find("a &lt;warning&gt;"), std::string::npos);
  // Both plots are inline SVG, one <svg> each; nothing is fetched.
  size_t svgs = 0;
  for (size_t at = html.find("<svg "); at != std::string::npos; at = html.find("<svg ", at + 1)) ++svgs;
  EXPECT_EQ(svgs, 2u);
  EXPECT_NE(html.find("data-plot=\"gyroscope-residual-x\""), std::string::npos);
  EXPECT_NE(html.find("data-plot=\"cam0-coverage\""), std::string::npos);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(std::regex_search(html, std::regex("(src|href)=\"https?:")), false);
  // vical report draws the same page from the files.
  EXPECT_EQ(RenderHtmlReport(dir.path().string()), html);
}

TEST(HtmlReport, RefusesAFolderWithoutResultsAndNamesADamagedFile) {
  testing::TempDir dir;
  try {
    RenderHtmlReport(dir.path().string());
    ADD_FAILURE() << "an empty folder gave a report";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("nothing to report"), std::string::npos) << e.what();
  }
  WriteCalibrationOutputs(SomeCalibration(), dir.path().string());
  std::string plots = ReadAll((dir.path() / "plots.json").string());
  plots.replace(plots.find("\"caption\""), 9, "\"captoin\"");
  std::ofstream((dir.path() / "plots.json").string()) << plots;
  try {
    RenderHtmlReport(dir.path().string());
    ADD_FAILURE() << "a damaged plots.json gave a report";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("plots.json: /sections/0/plots/0/caption: missing"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace vical
