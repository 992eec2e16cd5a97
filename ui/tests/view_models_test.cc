// The workbench's view-models, without a display: what the comparison and discovery panels show
// equals what `vical compare` and `vical discover` wrote, read here by a second JSON parser (Qt's).
#include <gtest/gtest.h>

#include <QCoreApplication>
#include <QEventLoop>
#include <QFile>
#include <QGuiApplication>
#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QTimer>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "core/pipeline/discovery_report.h"
#include "core/pipeline/plots_json.h"
#include "core/pipeline/run_files.h"
#include "core/pipeline/profile.h"
#include "core/pipeline/results_reader.h"
#include <yaml-cpp/yaml.h>
#include "core/util/error.h"
#include "plugins/all_plugins.h"
#include "ui/models/comparison_model.h"
#include "ui/models/coverage_model.h"
#include "ui/models/discovery_model.h"
#include "ui/models/frames_model.h"
#include "ui/models/opened_path.h"
#include "ui/models/profile_editor.h"
#include "ui/models/run_job.h"
#include "ui/models/scene_model.h"

namespace vical::ui {
namespace {

namespace fs = std::filesystem;

// Made by the ui_fixture test (make_fixture.sh), which ctest runs first.
std::string Fixture(const std::string& sub) { return (fs::path(VICAL_UI_FIXTURE) / sub).string(); }

QJsonObject ReadJson(const std::string& path) {
  QFile f(QString::fromStdString(path));
  EXPECT_TRUE(f.open(QIODevice::ReadOnly)) << path;
  QJsonParseError error;
  const QJsonDocument doc = QJsonDocument::fromJson(f.readAll(), &error);
  EXPECT_EQ(error.error, QJsonParseError::NoError) << path << ": " << error.errorString().toStdString();
  return doc.object();
}

// A JSON number or null (NaN), as vical writes non-finite values.
double Num(const QJsonValue& v) { return v.isNull() ? NAN : v.toDouble(); }

void ExpectSame(double shown, const QJsonValue& json, const std::string& what) {
  const double expected = Num(json);
  if (std::isnan(expected)) EXPECT_TRUE(std::isnan(shown)) << what;
  else EXPECT_EQ(shown, expected) << what;  // exactly: %.17g round-trips
}

class ViewModels : public testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(fs::exists(Fixture("discover/discovery.json")))
        << VICAL_UI_FIXTURE << " is incomplete: run through ctest (its ui_fixture test makes the data)";
  }
};

TEST_F(ViewModels, ComparisonModelReproducesComparisonJson) {
  const ComparisonData data = LoadComparison(Fixture("compare"));
  FitTableModel fits;
  fits.SetData(&data);
  const QJsonArray models = ReadJson(Fixture("compare/comparison.json"))["models"].toArray();
  ASSERT_EQ(fits.rowCount(), models.size());
  ASSERT_EQ(fits.rowCount(), 3);
  double best_bic = INFINITY;
  for (const auto& m : models) best_bic = std::min(best_bic, m.toObject()["bic"].toDouble());
  auto cell = [&](int row, int column) { return fits.data(fits.index(row, column), Qt::UserRole); };
  for (int r = 0; r < fits.rowCount(); ++r) {
    const QJsonObject m = models[r].toObject();
    const std::string at = "row " + std::to_string(r) + " ";
    EXPECT_EQ(cell(r, FitTableModel::kModel).toString(), m["imu_model"].toString());
    QStringList effects;
    for (const auto& e : m["effects"].toArray()) effects << e.toString();
    EXPECT_EQ(fits.data(fits.index(r, FitTableModel::kEffects), Qt::DisplayRole).toString(), effects.join(", "));
    EXPECT_EQ(cell(r, FitTableModel::kParameters).toDouble(), m["num_parameters"].toDouble());
    ExpectSame(cell(r, FitTableModel::kFinalCost).toDouble(), m["final_cost"], at + "final_cost");
    ExpectSame(cell(r, FitTableModel::kNeg2LogLikelihood).toDouble(), m["neg2_log_likelihood"], at + "-2 ln L");
    ExpectSame(cell(r, FitTableModel::kAic).toDouble(), m["aic"], at + "aic");
    ExpectSame(cell(r, FitTableModel::kBic).toDouble(), m["bic"], at + "bic");
    EXPECT_EQ(cell(r, FitTableModel::kDeltaBic).toDouble(), m["bic"].toDouble() - best_bic) << at;
    const QJsonObject rms = m["residual_rms"].toObject();
    ExpectSame(cell(r, FitTableModel::kCameraRms).toDouble(), rms["reprojection_px"], at + "reprojection");
    ExpectSame(cell(r, FitTableModel::kGyroRms).toDouble(), rms["gyro_rad_s"], at + "gyro");
    ExpectSame(cell(r, FitTableModel::kAccelRms).toDouble(), rms["accel_m_s2"], at + "accel");
    ExpectSame(cell(r, FitTableModel::kTimeOffset).toDouble(), m["timeshift_cam_imu"], at + "timeshift");
    ExpectSame(cell(r, FitTableModel::kWallTime).toDouble(), m["wall_s"], at + "wall_s");
    EXPECT_EQ(cell(r, FitTableModel::kConverged).toBool(), m["converged"].toBool());
    // The translation cell shows each component in mm with its sigma.
    const QString t = fits.data(fits.index(r, FitTableModel::kTranslation), Qt::DisplayRole).toString();
    EXPECT_EQ(t.count(QString::fromUtf8("\u00b1")), 3) << t.toStdString();
    EXPECT_EQ(fits.data(fits.index(r, FitTableModel::kModel), Qt::CheckStateRole).toInt(), Qt::Checked);
  }

  // The parameter table: every component of every fit's parameters, value and sigma exactly;
  // a rotation as its rotation vector from the best fit's (0 for the best fit itself).
  ParameterTableModel parameters;
  parameters.SetData(&data);
  ASSERT_EQ(parameters.columnCount(), 3);
  const QJsonArray best_params = models[static_cast<int>(data.best)].toObject()["parameters"].toArray();
  EXPECT_EQ(models[static_cast<int>(data.best)].toObject()["bic"].toDouble(), best_bic);
  int checked = 0, differing = 0;
  for (int c = 0; c < 3; ++c) {
    for (const auto& pv : models[c].toObject()["parameters"].toArray()) {
      const QJsonObject p = pv.toObject();
      const QJsonArray value = p["value"].toArray(), sigma = p["sigma"].toArray();
      const bool rotation = value.size() == 4 && sigma.size() == 3;
      QJsonObject best;
      for (const auto& b : best_params)
        if (b.toObject()["name"] == p["name"]) best = b.toObject();
      for (int k = 0; k < sigma.size(); ++k) {
        int row = -1;
        for (int i = 0; i < parameters.rowCount(); ++i)
          if (parameters.Rows()[i].parameter == p["name"].toString().toStdString() && parameters.Rows()[i].component == k) row = i;
        ASSERT_GE(row, 0) << p["name"].toString().toStdString();
        const QModelIndex index = parameters.index(row, c);
        ExpectSame(parameters.data(index, Qt::UserRole + 1).toDouble(), sigma[k], "sigma");
        if (rotation) {
          if (c == static_cast<int>(data.best)) EXPECT_NEAR(parameters.data(index, Qt::UserRole).toDouble(), 0, 1e-12);
          continue;
        }
        ExpectSame(parameters.data(index, Qt::UserRole).toDouble(), value[k], "value");
        // Highlighted exactly where it differs from the best fit's by more than the combined sigma.
        if (!best.isEmpty() && best["value"].toArray().size() == value.size()) {
          const double d = value[k].toDouble() - best["value"].toArray()[k].toDouble();
          const double s = std::hypot(Num(sigma[k]), Num(best["sigma"].toArray()[k]));
          const bool differs = std::isfinite(s) && std::abs(d) > s;
          EXPECT_EQ(parameters.Rows()[row].cells[c].differs, differs) << p["name"].toString().toStdString() << k;
          EXPECT_EQ(parameters.data(index, Qt::BackgroundRole).isValid(), differs);
          differing += differs;
        }
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 50);
  // The device has a gyroscope scale error that basic cannot model: its biases differ from the best fit's.
  EXPECT_GT(differing, 0);
}

TEST_F(ViewModels, OverlayDrawsExactlyTheVisibleFits) {
  const ComparisonData data = LoadComparison(Fixture("compare"));
  ASSERT_EQ(data.fits.size(), 3u);
  const std::string name = "gyroscope-residual-x";
  size_t own[3];
  for (size_t i = 0; i < 3; ++i) {
    own[i] = 0;
    for (const auto& s : data.fits[i].plots)
      for (const auto& p : s.plots)
        if (p.name == name) own[i] = p.series.size();
    ASSERT_GT(own[i], 0u);
  }
  const auto all = OverlayPlot(data, {true, true, true}, name);
  ASSERT_TRUE(all);
  EXPECT_EQ(all->series.size(), own[0] + own[1] + own[2]);
  const auto two = OverlayPlot(data, {true, false, true}, name);
  ASSERT_TRUE(two);
  EXPECT_EQ(two->series.size(), own[0] + own[2]);
  for (const auto& s : two->series) EXPECT_NE(s.color, FitColour(1));
  // One fit alone keeps its own plot, series for series.
  const auto one = OverlayPlot(data, {false, true, false}, name);
  ASSERT_TRUE(one);
  ASSERT_EQ(one->series.size(), own[1]);
  EXPECT_FALSE(OverlayPlot(data, {false, false, false}, name));
  EXPECT_NE(all->caption.find(data.fits[2].fit.imu_model), std::string::npos);
  // The measurements are the same for every fit: drawn once.
  const auto pm = OverlayPlot(data, {true, true, true}, "gyroscope-predicted-vs-measured");
  ASSERT_TRUE(pm);
  int measured = 0, predicted = 0;
  for (const auto& s : pm->series) measured += s.label.rfind("measured", 0) == 0, predicted += s.label.rfind("measured", 0) != 0;
  EXPECT_EQ(measured, 3);       // x, y, z once
  EXPECT_EQ(predicted, 3 * 3);  // each fit's prediction of x, y and z
}

TEST_F(ViewModels, DiscoveryModelReproducesDiscoveryJson) {
  const DiscoveryData data = LoadDiscovery(Fixture("discover"));
  const QJsonObject doc = ReadJson(Fixture("discover/discovery.json"));
  const QJsonArray steps = doc["steps"].toArray();
  StepTableModel table;
  table.SetData(&data);
  CandidateTableModel candidates;
  candidates.SetData(&data);
  ASSERT_EQ(table.rowCount(), steps.size());
  ASSERT_GE(table.rowCount(), 2);  // two hidden effects: at least two accepting steps and the last
  int accepted = 0;
  for (int r = 0; r < table.rowCount(); ++r) {
    const QJsonObject s = steps[r].toObject();
    auto cell = [&](int c) { return table.data(table.index(r, c), Qt::UserRole); };
    EXPECT_EQ(table.data(table.index(r, StepTableModel::kModel), Qt::DisplayRole).toString(),
              s["model"].toObject()["imu_model"].toString());
    ExpectSame(cell(StepTableModel::kCost).toDouble(), s["cost"], "cost");
    ExpectSame(cell(StepTableModel::kBic).toDouble(), s["bic"], "bic");
    EXPECT_EQ(cell(StepTableModel::kParameters).toInt(), s["num_parameters"].toInt());
    EXPECT_EQ(cell(StepTableModel::kAccepted).toString(), s["accepted"].isNull() ? QString() : s["accepted"].toString());
    if (s.contains("measured_gain")) {
      ExpectSame(cell(StepTableModel::kDeltaCost).toDouble(), s["measured_gain"].toObject()["delta_cost"], "delta_cost");
      ExpectSame(cell(StepTableModel::kDeltaBic).toDouble(), s["measured_gain"].toObject()["delta_bic"], "delta_bic");
    } else {
      EXPECT_TRUE(std::isnan(cell(StepTableModel::kDeltaBic).toDouble()));
    }
    EXPECT_EQ(table.data(table.index(r, StepTableModel::kDecision), Qt::DisplayRole).toString(), s["decision"].toString());
    accepted += !s["accepted"].isNull();

    candidates.SetStep(r);
    const QJsonArray cands = s["candidates"].toArray();
    ASSERT_EQ(candidates.rowCount(), cands.size());
    for (int k = 0; k < cands.size(); ++k) {
      const QJsonObject c = cands[k].toObject();
      auto cc = [&](int col) { return candidates.data(candidates.index(k, col), Qt::UserRole); };
      EXPECT_EQ(cc(CandidateTableModel::kEffect).toString(), c["effect"].toString());
      ExpectSame(cc(CandidateTableModel::kStatistic).toDouble(), c["statistic"], "statistic");
      EXPECT_EQ(cc(CandidateTableModel::kDof).toInt(), c["dof"].toInt());
      ExpectSame(cc(CandidateTableModel::kPValue).toDouble(), c["p_value"], "p_value");
      ExpectSame(cc(CandidateTableModel::kLog10PAdjusted).toDouble(), c["log10_p_adjusted"], "log10_p_adjusted");
      ExpectSame(cc(CandidateTableModel::kPredictedGain).toDouble(), c["predicted_gain"], "predicted_gain");
      EXPECT_EQ(cc(CandidateTableModel::kAccepted).toBool(), c["effect"] == s["accepted"]);
    }
    // Each step has its model's residual plots, and the model after it.
    EXPECT_FALSE(StepPlotsBefore(data, r).empty()) << "step " << r + 1;
    EXPECT_FALSE(StepPlotsAfter(data, r).empty()) << "step " << r + 1;
  }
  QStringList causes;
  for (const auto& c : doc["causes"].toArray()) causes << c.toString();
  EXPECT_EQ(static_cast<int>(data.file.causes.size()), causes.size());
  EXPECT_GE(accepted, 2);
  EXPECT_NE(data.summary.find("vical model discovery"), std::string::npos);
  // The after-plots of the last step are the final model's.
  const auto last = StepPlotsAfter(data, table.rowCount() - 1);
  const auto final_plots = ReadPlotsJson(Fixture("discover/plots/final.json"));
  ASSERT_EQ(last.size(), final_plots.size());
  EXPECT_EQ(last[0].plots.size(), final_plots[0].plots.size());
}

TEST_F(ViewModels, PathsAreRecognisedOrRefusedByName) {
  EXPECT_EQ(ClassifyPath(Fixture("device")), PathKind::kDataset);
  EXPECT_EQ(ClassifyPath(Fixture("compare")), PathKind::kComparison);
  EXPECT_EQ(ClassifyPath(Fixture("discover")), PathKind::kDiscovery);
  EXPECT_EQ(ClassifyPath(Fixture("compare/basic")), PathKind::kResults);
  EXPECT_EQ(ClassifyPath(Fixture("compare/comparison.json")), PathKind::kComparison);
  try {
    ClassifyPath(Fixture("device/mav0"));  // inside a dataset: not one
    ADD_FAILURE() << "accepted mav0/";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not a dataset, profile or vical output folder"), std::string::npos) << e.what();
  }
  // A truncated comparison.json is refused naming the file.
  const fs::path tmp = fs::temp_directory_path() / ("vical-ui-" + std::to_string(::getpid()));
  fs::create_directories(tmp);
  std::ifstream in(Fixture("compare/comparison.json"));
  const std::string good((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::ofstream(tmp / "comparison.json") << good.substr(0, good.size() / 3);
  try {
    LoadComparison(tmp.string());
    ADD_FAILURE() << "accepted a truncated comparison.json";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find((tmp / "comparison.json").string()), std::string::npos) << e.what();
  }
  fs::remove_all(tmp);
}

// Two fits' residuals subtracted sample by sample: the difference of their predictions. basic
// cannot model the device's 2.7 % gyroscope scale error, so its gyroscope prediction differs from
// size-effect's far more than intrinsic's (which models it) does.
TEST_F(ViewModels, ResidualDifferenceIsTheDifferenceOfThePredictions) {
  const ComparisonData data = LoadComparison(Fixture("compare"));
  ASSERT_EQ(data.fits[0].fit.imu_model, "basic");
  ASSERT_EQ(data.fits[1].fit.imu_model, "intrinsic");
  ASSERT_EQ(data.fits[2].fit.imu_model, "size-effect");
  auto rms = [&](size_t a, size_t b, const std::string& sensor) -> double {
    for (const auto& d : ResidualDifferences(data, a, b))
      if (d.sensor == sensor) {
        double sq = 0;
        for (const auto& v : d.difference) sq += v.squaredNorm();
        return std::sqrt(sq / (3.0 * d.difference.size()));
      }
    return NAN;
  };
  const double basic = rms(0, 2, "gyroscope"), intrinsic = rms(1, 2, "gyroscope");
  std::printf("gyroscope prediction RMS difference to size-effect: basic %.3g, intrinsic %.3g rad/s\n", basic, intrinsic);
  EXPECT_GT(basic, 5 * intrinsic);
  // Sample 100 of the gyroscope, read from the two files by hand.
  auto line = [&](const std::string& folder, int index) {
    std::ifstream in(folder + "/imu-residuals.csv");
    std::string l;
    int k = -1;
    while (std::getline(in, l))
      if (l.rfind("gyroscope,", 0) == 0 && ++k == index) return l;
    return std::string();
  };
  double ta, xa, ya, za, tb, xb, yb, zb;
  ASSERT_EQ(std::sscanf(line(data.fits[0].folder, 100).c_str(), "gyroscope,%lf,%lf,%lf,%lf", &ta, &xa, &ya, &za), 4);
  ASSERT_EQ(std::sscanf(line(data.fits[2].folder, 100).c_str(), "gyroscope,%lf,%lf,%lf,%lf", &tb, &xb, &yb, &zb), 4);
  ASSERT_EQ(ta, tb);
  const auto diffs = ResidualDifferences(data, 0, 2);
  const ResidualDifference& g = diffs[0].sensor == "gyroscope" ? diffs[0] : diffs[1];
  EXPECT_EQ(g.t_s[100], ta);
  EXPECT_EQ(g.difference[100], Eigen::Vector3d(xa - xb, ya - yb, za - zb));
  EXPECT_EQ(ResidualDifferencePlots(data, 0, 2).size(), 6u);  // two sensors, three axes
}

// A results folder opened alone gets the same -2 ln L, AIC and BIC as vical compare gave it
// (computed here from results.json's noise levels, there from the report).
TEST_F(ViewModels, AResultsFolderHasTheComparisonsCriteria) {
  const ComparisonData all = LoadComparison(Fixture("compare"));
  for (const ComparisonFit& f : all.fits) {
    const ComparisonData one = LoadResultsFolder(f.folder);
    ASSERT_EQ(one.fits.size(), 1u);
    const ComparedFit& a = one.fits[0].fit;
    EXPECT_EQ(a.num_parameters, f.fit.num_parameters) << f.label;
    EXPECT_EQ(a.num_measurements, f.fit.num_measurements) << f.label;
    EXPECT_NEAR(a.neg2_log_likelihood, f.fit.neg2_log_likelihood, 1e-9 * std::abs(f.fit.neg2_log_likelihood)) << f.label;
    EXPECT_NEAR(a.bic, f.fit.bic, 1e-9 * std::abs(f.fit.bic)) << f.label;
    EXPECT_NEAR(a.aic, f.fit.aic, 1e-9 * std::abs(f.fit.aic)) << f.label;
  }
}

// The frames model shows the ledger as written; marking by threshold marks exactly the used frames
// above it.
TEST_F(ViewModels, FramesModelShowsTheLedgerAndMarksByThreshold) {
  const FramesData data = LoadFrames(Fixture("compare/basic"));
  const QJsonObject doc = ReadJson(Fixture("compare/basic/frames.json"));
  const QJsonArray frames = doc["frames"].toArray();
  FrameTableModel model;
  model.SetData(&data);
  ASSERT_EQ(model.rowCount(), frames.size());
  ASSERT_GT(model.rowCount(), 100);
  EXPECT_EQ(data.width, 752);
  int used = 0;
  std::vector<double> rms;
  for (int r = 0; r < model.rowCount(); ++r) {
    const QJsonObject f = frames[r].toObject();
    EXPECT_EQ(model.data(model.index(r, FrameTableModel::kTime), Qt::UserRole).toLongLong(), f["t_ns"].toVariant().toLongLong());
    EXPECT_EQ(model.data(model.index(r, FrameTableModel::kCorners), Qt::UserRole).toInt(), f["corners"].toInt());
    EXPECT_EQ(model.data(model.index(r, FrameTableModel::kUsed), Qt::UserRole).toBool(), f["used"].toBool());
    ExpectSame(model.data(model.index(r, FrameTableModel::kReprojection), Qt::UserRole).toDouble(), f["reprojection_px_rms"], "rms");
    EXPECT_EQ(model.data(model.index(r, FrameTableModel::kReason), Qt::UserRole).toString(), f["reason"].toString());
    if (f["used"].toBool()) {
      ++used;
      rms.push_back(f["reprojection_px_rms"].toDouble());
      EXPECT_EQ(FrameCorners(data, data.ledger.frames[r].t_ns).size(), static_cast<size_t>(f["corners"].toInt()));
    } else {
      EXPECT_FALSE(f["reason"].toString().isEmpty());
    }
  }
  ASSERT_GT(used, 100);
  std::sort(rms.begin(), rms.end());
  const double threshold = rms[rms.size() - 6];  // the 5 frames above it
  EXPECT_EQ(model.MarkAbove(threshold), 5);
  EXPECT_EQ(model.ExcludedTimestamps().size(), 5u);
  model.ClearMarks();
  EXPECT_TRUE(model.ExcludedTimestamps().empty());
  // Frames the fit did not use cannot be marked.
  for (int r = 0; r < model.rowCount(); ++r)
    if (!data.ledger.frames[r].used) {
      model.SetMarked(r, true);
      EXPECT_EQ(model.MarkedCount(), 0);
      break;
    }
}

// Frames left out in the workbench give the result of `vical calibrate` with the same frames
// excluded in a profile written by hand (here with yaml-cpp from the run's profile.yaml).
TEST_F(ViewModels, ExcludingFramesEqualsCalibrateWithThoseFramesExcluded) {
  const FramesData data = LoadFrames(Fixture("compare/basic"));
  ASSERT_FALSE(data.profile_path.empty());
  FrameTableModel model;
  model.SetData(&data);
  std::vector<double> rms;
  for (const auto& f : data.ledger.frames)
    if (f.used) rms.push_back(f.reprojection_px_rms);
  std::sort(rms.begin(), rms.end());
  ASSERT_EQ(model.MarkAbove(rms[rms.size() - 9]), 8);
  const std::vector<int64_t> excluded = model.ExcludedTimestamps();
  const fs::path tmp = fs::temp_directory_path() / ("vical-ui-exclude-" + std::to_string(::getpid()));
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  // The workbench's way: its profile, run by its job code.
  const std::string gui_profile = (tmp / "gui.yaml").string();
  WriteExclusionProfile(data, excluded, gui_profile);
  PluginRegistry registry;
  RegisterAllPlugins(&registry);
  RunRequest request;
  request.kind = RunRequest::Kind::kCalibrate;
  request.profile = gui_profile;
  fs::create_directories(tmp / "gui");
  ExecuteRun(request, &registry, {}, (tmp / "gui").string());
  // By hand: the run's profile with data.exclude_frames added, and the vical executable.
  YAML::Node doc = YAML::LoadFile(data.profile_path);
  for (int64_t t : excluded) doc["data"]["exclude_frames"][data.ledger.camera].push_back(std::to_string(t));
  const std::string hand_profile = (tmp / "hand.yaml").string();
  std::ofstream(hand_profile) << doc;
  const std::string cmd = std::string(VICAL_BINARY) + " calibrate --quiet --profile " + hand_profile + " --out " +
                          (tmp / "cli").string() + " > " + (tmp / "cli.log").string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const ResultsFile a = ReadResultsJson((tmp / "gui" / "results.json").string());
  const ResultsFile b = ReadResultsJson((tmp / "cli" / "results.json").string());
  const ResultsFile before = ReadResultsJson(Fixture("compare/basic/results.json"));
  EXPECT_EQ(a.frames_used, before.frames_used - 8);
  EXPECT_EQ(b.frames_used, a.frames_used);
  // The same computation on the same data: the same numbers (to rounding in the last digits).
  EXPECT_LT((a.T_cam_imu - b.T_cam_imu).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NEAR(a.timeshift_cam_imu_s, b.timeshift_cam_imu_s, 1e-15);
  EXPECT_NEAR(a.solver_final_cost, b.solver_final_cost, 1e-9 * b.solver_final_cost);
  // The ledger of the refit lists the frames as excluded by the profile.
  const FrameLedger l = ReadFrameLedger((tmp / "gui").string());
  int by_profile = 0;
  for (const auto& f : l.frames) by_profile += f.reason.rfind("excluded by the profile", 0) == 0;
  EXPECT_EQ(by_profile, 8);
  // And a frame left out moved the estimate by less than its sigma would allow for 8 of ~580 frames.
  EXPECT_LT((a.T_cam_imu.topRightCorner<3, 1>() - before.T_cam_imu.topRightCorner<3, 1>()).norm(),
            3 * before.sigma_translation_m.norm());
  fs::remove_all(tmp);
}

// The 3D scene of the comparison: the target's 144 points, the trajectory at every frame with a
// pose, the IMU and camera frames with a ghost per other fit, the size-effect fit's three axes.
TEST_F(ViewModels, SceneHasTheTargetTrajectoryFramesAndAxes) {
  const ComparisonData comparison = LoadComparison(Fixture("compare"));
  const FramesData frames = LoadFrames(comparison.fits[comparison.best].folder);
  PluginRegistry registry;
  RegisterAllPlugins(&registry);
  const Scene s = BuildScene(comparison, frames, registry);
  EXPECT_EQ(s.target_points.size(), 144u) << s.target_note;  // aprilgrid 6 x 6 tags, 4 corners each
  size_t with_pose = 0;
  for (const auto& f : frames.ledger.frames) with_pose += f.has_pose;
  EXPECT_EQ(s.trajectory.size(), with_pose);
  ASSERT_EQ(s.frames.size(), 1 + comparison.fits.size());
  // The camera is where T_cam_imu puts it: T_target_cam = T_target_imu T_cam_imu^-1.
  const Pose T_cam_imu = Pose::FromMatrix(comparison.fits[comparison.best].fit.T_cam_imu);
  const Pose expected = s.frames[0].T_target_frame * T_cam_imu.Inverse();
  EXPECT_LT((s.frames[1].T_target_frame.t - expected.t).norm(), 1e-12);
  // Independently of that formula: the frame was used, so the camera saw the target there; every
  // target point lies in front of it (positive depth in the camera frame).
  const Pose T_cam_target = s.frames[1].T_target_frame.Inverse();
  int in_front = 0;
  for (const auto& p : s.target_points) in_front += (T_cam_target * p).z() > 0;
  EXPECT_EQ(in_front, static_cast<int>(s.target_points.size()));
  EXPECT_EQ(comparison.fits[comparison.best].fit.imu_model, "size-effect");
  ASSERT_EQ(s.axes.size(), 3u);
  // The y axis' accelerometer sits at 5 r_y from the IMU origin (enlarged).
  const ParameterEstimate* ry = nullptr;
  for (const auto& p : comparison.fits[comparison.best].fit.parameters)
    if (p.name == "imu.ry_i") ry = &p;
  ASSERT_TRUE(ry);
  EXPECT_NEAR((s.axes[1].center_target - s.frames[0].T_target_frame.t).norm(), 5 * ry->value.norm(), 1e-12);
  EXPECT_NEAR(s.axes[1].radii.x(), std::max(0.0005, 15 * ry->sigma.x()), 1e-15);
  // Coloured by residual: used frames carry their RMS, the others none.
  SceneOptions by_residual;
  by_residual.colour = TrajectoryColour::kResidual;
  const Scene r = BuildScene(comparison, frames, registry, by_residual);
  size_t finite = 0;
  for (double v : r.trajectory_scalar) finite += std::isfinite(v);
  size_t used_with_pose = 0;
  for (const auto& f : frames.ledger.frames) used_with_pose += f.has_pose && f.used;
  EXPECT_EQ(finite, used_with_pose);
}

// The profile editor's choices come from the registry; what it saves is what one writes by hand
// for the same choices, `vical profile check` accepts it, and a wrong choice is named.
TEST_F(ViewModels, ProfileEditorSavesWhatOneWritesByHand) {
  PluginRegistry registry;
  RegisterAllPlugins(&registry);
  ProfileEditor e(&registry);
  std::vector<std::string> models;
  for (const auto& c : e.Choices(PluginKind::kImuModel)) {
    models.push_back(c.name);
    EXPECT_FALSE(c.description.empty()) << c.name;
  }
  EXPECT_EQ(models, registry.Names(PluginKind::kImuModel));
  e.imu_model = "size-effect";
  bool offers_displacement = false;
  for (const auto& x : e.AvailableEffects()) offers_displacement |= x.name == "accel-axis-displacement";
  EXPECT_TRUE(offers_displacement);
  e.data_path = Fixture("device");
  e.imu_model = "intrinsic";
  e.effects = {"time-offset", "gyro-scale-misalignment"};
  e.reprojection_sigma_px = 0.5;
  const std::string hand = "schema_version: 1\ndata:\n  source: asl\n  path: " + Fixture("device") +
                           "\n  camera: cam0\nmodel:\n  imu_model: intrinsic\n  camera_error: corner\n"
                           "  effects: [time-offset, gyro-scale-misalignment]\nestimation:\n  reprojection_sigma_px: 0.5\n";
  EXPECT_EQ(e.Yaml(), hand);
  EXPECT_EQ(e.Validate(), "");
  const fs::path tmp = fs::temp_directory_path() / ("vical-ui-editor-" + std::to_string(::getpid()));
  fs::create_directories(tmp);
  e.Save((tmp / "saved.yaml").string());
  std::ofstream((tmp / "hand.yaml").string()) << hand;
  const std::string check = std::string(VICAL_BINARY) + " profile check " + (tmp / "saved.yaml").string() + " > " +
                            (tmp / "check.txt").string() + " 2>&1";
  EXPECT_EQ(std::system(check.c_str()), 0) << check;
  EXPECT_EQ(ProfileToYaml(LoadProfile((tmp / "saved.yaml").string())), ProfileToYaml(LoadProfile((tmp / "hand.yaml").string())));
  // Opened again, it shows the same choices.
  ProfileEditor again(&registry);
  again.Load((tmp / "saved.yaml").string());
  EXPECT_EQ(again.imu_model, "intrinsic");
  EXPECT_EQ(again.effects, e.effects);
  EXPECT_EQ(again.reprojection_sigma_px, 0.5);
  EXPECT_EQ(again.Validate(), "");
  // Wrong choices are named with what would be valid.
  e.effects = {"time-offset", "accel-axis-displacement"};
  EXPECT_NE(e.Validate().find("accel-axis-displacement"), std::string::npos) << e.Validate();
  EXPECT_NE(e.Validate().find("model.effects"), std::string::npos) << e.Validate();
  EXPECT_THROW(e.Save((tmp / "bad.yaml").string()), Error);
  EXPECT_FALSE(fs::exists(tmp / "bad.yaml"));
  e.effects = {"time-offset"};
  e.imu_model = "no-such-model";
  EXPECT_NE(e.Validate().find("size-effect"), std::string::npos) << e.Validate();
  e.imu_model = "basic";
  e.reprojection_sigma_px = -1;
  EXPECT_NE(e.Validate().find("reprojection_sigma_px"), std::string::npos) << e.Validate();
  fs::remove_all(tmp);
}

// The workbench's detect writes what `vical detect` writes (coverage.json byte for byte).
TEST_F(ViewModels, DetectWritesWhatTheCommandLineWrites) {
  PluginRegistry registry;
  RegisterAllPlugins(&registry);
  const fs::path tmp = fs::temp_directory_path() / ("vical-ui-detect-" + std::to_string(::getpid()));
  fs::remove_all(tmp);
  fs::create_directories(tmp / "gui");
  RunRequest request;
  request.kind = RunRequest::Kind::kDetect;
  request.data = Fixture("device");
  ExecuteRun(request, &registry, {}, (tmp / "gui").string());
  const std::string cmd = std::string(VICAL_BINARY) + " detect --quiet --data " + Fixture("device") + " --out " +
                          (tmp / "cli").string() + " > /dev/null 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  auto text = [](const fs::path& p) {
    std::ifstream in(p);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  const std::string a = text(tmp / "gui" / "coverage.json"), b = text(tmp / "cli" / "coverage.json");
  EXPECT_FALSE(a.empty());
  EXPECT_EQ(a, b);
  EXPECT_TRUE(fs::exists(tmp / "gui" / "report.html"));
  fs::remove_all(tmp);
}

// The coverage panel's model shows what `vical detect` wrote: the table reproduces coverage.json
// (read by Qt's parser), the heat map and histograms are plots.json's, the overlays are the files
// the run drew. The workbench's own Detect with the same option (--overlays 10) writes the same.
TEST_F(ViewModels, CoverageModelReproducesCoverageJsonAndTheOverlays) {
  const std::string cli = Fixture("rendered-detect");
  const CoverageData data = LoadCoverage(cli);
  const QJsonObject doc = ReadJson(cli + "/coverage.json");
  const QJsonArray cameras = doc["cameras"].toArray();
  CoverageTableModel table;
  table.SetData(&data);
  ASSERT_EQ(table.rowCount(), cameras.size());
  ASSERT_EQ(table.rowCount(), 1);
  const std::vector<PlotSection> written = ReadPlotsJson(cli + "/plots.json");
  for (int r = 0; r < table.rowCount(); ++r) {
    const QJsonObject c = cameras[r].toObject();
    auto cell = [&](int col) { return table.data(table.index(r, col), Qt::UserRole); };
    EXPECT_EQ(cell(CoverageTableModel::kCamera).toString(), c["camera"].toString());
    EXPECT_EQ(cell(CoverageTableModel::kFrames).toInt(), c["frames"].toInt());
    EXPECT_EQ(cell(CoverageTableModel::kWithTarget).toInt(), c["frames_with_target"].toInt());
    EXPECT_EQ(cell(CoverageTableModel::kWithPose).toInt(), c["frames_with_pose"].toInt());
    EXPECT_EQ(cell(CoverageTableModel::kCorners).toLongLong(), static_cast<qlonglong>(c["corners"].toDouble()));
    ExpectSame(cell(CoverageTableModel::kCovered).toDouble(), c["covered_fraction"], "covered_fraction");
    ExpectSame(cell(CoverageTableModel::kLeft).toDouble(), c["border_share"].toObject()["left"], "left");
    ExpectSame(cell(CoverageTableModel::kBottom).toDouble(), c["border_share"].toObject()["bottom"], "bottom");
    EXPECT_EQ(cell(CoverageTableModel::kHints).toInt(), c["hints"].toArray().size());
    EXPECT_GT(c["frames_with_target"].toInt(), 40);  // 4 s at 20 Hz, the board in view
    // The heat map: the file's counts, and the total is the corners.
    const QJsonArray heat = c["heat_map"].toObject()["corners"].toArray();
    const std::vector<Plot> shown = CameraCoveragePlots(data, r);
    ASSERT_FALSE(shown.empty());
    ASSERT_TRUE(shown[0].heatmap);
    ASSERT_EQ(static_cast<int>(shown[0].heatmap->values.size()), heat.size());
    double total = 0;
    for (int k = 0; k < heat.size(); ++k) {
      const double v = shown[0].heatmap->values[k];
      EXPECT_EQ(std::isnan(v) ? 0 : v, heat[k].toDouble()) << "cell " << k;
      total += heat[k].toDouble();
    }
    EXPECT_EQ(total, c["corners"].toDouble());
    // The same plots as plots.json's section of this camera (what report.html draws).
    ASSERT_EQ(shown.size(), written[r].plots.size());
    for (size_t k = 0; k < shown.size(); ++k) {
      EXPECT_EQ(shown[k].name, written[r].plots[k].name);
      EXPECT_EQ(shown[k].caption, written[r].plots[k].caption);
      ASSERT_EQ(shown[k].series.size(), written[r].plots[k].series.size());
      for (size_t j = 0; j < shown[k].series.size(); ++j) EXPECT_EQ(shown[k].series[j].y, written[r].plots[k].series[j].y);
    }
    // Overlays: every 10th image, in time order.
    const std::string camera = c["camera"].toString().toStdString();
    ASSERT_TRUE(data.overlays.count(camera));
    const auto& overlays = data.overlays.at(camera);
    size_t on_disk = 0;
    for (const auto& e : fs::directory_iterator(cli + "/overlays/" + camera)) on_disk += e.path().extension() == ".png";
    EXPECT_EQ(overlays.size(), on_disk);
    EXPECT_EQ(static_cast<int>(overlays.size()), (c["frames"].toInt() + 9) / 10);
    for (size_t k = 1; k < overlays.size(); ++k)
      EXPECT_LT(std::stoll(fs::path(overlays[k - 1]).stem().string()), std::stoll(fs::path(overlays[k]).stem().string()));
  }
  EXPECT_NE(data.summary.find("corners"), std::string::npos);

  // The workbench's Detect with the same outputs option writes the same coverage and overlays.
  PluginRegistry registry;
  RegisterAllPlugins(&registry);
  const fs::path gui = fs::temp_directory_path() / ("vical-ui-detect-overlays-" + std::to_string(::getpid()));
  fs::remove_all(gui);
  fs::create_directories(gui);
  RunRequest request;
  request.kind = RunRequest::Kind::kDetect;
  request.data = Fixture("rendered");
  request.detect_options = {{"--overlays", "10"}};
  EXPECT_NE(request.CommandLine().find(" --overlays 10"), std::string::npos) << request.CommandLine();
  ExecuteRun(request, &registry, {}, gui.string());
  auto text = [](const fs::path& p) {
    std::ifstream in(p);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  // coverage.json names the dataset it read: the same folder both times.
  EXPECT_EQ(text(gui / "coverage.json"), text(fs::path(cli) / "coverage.json"));
  const CoverageData mine = LoadCoverage(gui.string());
  ASSERT_EQ(mine.overlays.size(), data.overlays.size());
  for (const auto& [camera, files] : data.overlays) {
    ASSERT_EQ(mine.overlays.at(camera).size(), files.size()) << camera;
    for (size_t k = 0; k < files.size(); ++k)
      EXPECT_EQ(fs::path(mine.overlays.at(camera)[k]).filename(), fs::path(files[k]).filename());
  }
  fs::remove_all(gui);
}

// A discovery step as the live panel gets it (DiscoveryStepJson read back) equals the step that
// discovery.json lists: the steps the final certification leaves alone field by field, their
// plots those of plots/step-<k>.json.
TEST_F(ViewModels, LiveDiscoveryStepsAreTheStepsTheFileLists) {
  PluginRegistry registry;
  RegisterAllPlugins(&registry);
  const fs::path out = fs::temp_directory_path() / ("vical-ui-live-discovery-" + std::to_string(::getpid()));
  fs::remove_all(out);
  fs::create_directories(out);
  RunRequest request;
  request.kind = RunRequest::Kind::kDiscover;
  request.data = Fixture("device");
  DiscoveryData live = LiveDiscovery(out.string());
  RunCallbacks cb;
  std::vector<size_t> rows_when_received;
  cb.discovery_step = [&](const DiscoveryStep& s) {
    LiveDiscoveryStep step;
    step.step = ReadDiscoveryStepJson(DiscoveryStepJson(s), "step");
    step.plots = {DiscoveryStepPlots(s, static_cast<int>(live.file.steps.size()))};
    AppendLiveStep(&live, step);
    rows_when_received.push_back(live.file.steps.size());
  };
  ExecuteRun(request, &registry, cb, out.string());
  const DiscoveryData file = LoadDiscovery(out.string());
  ASSERT_EQ(live.file.steps.size(), file.file.steps.size());
  ASSERT_GE(file.file.steps.size(), 3u);  // two effects and the step that stops
  for (size_t k = 0; k < rows_when_received.size(); ++k) EXPECT_EQ(rows_when_received[k], k + 1);
  for (size_t k = 0; k < file.file.steps.size(); ++k) {
    const DiscoveryFileStep& a = live.file.steps[k];
    const DiscoveryFileStep& b = file.file.steps[k];
    EXPECT_EQ(a.accepted, b.accepted) << k;
    EXPECT_EQ(a.decision, b.decision) << k;
    ASSERT_EQ(a.candidates.size(), b.candidates.size()) << k;
    for (size_t j = 0; j < a.candidates.size(); ++j) {
      EXPECT_EQ(a.candidates[j].effect, b.candidates[j].effect);
      EXPECT_EQ(a.candidates[j].statistic, b.candidates[j].statistic);
      EXPECT_EQ(a.candidates[j].log10_p_adjusted, b.candidates[j].log10_p_adjusted);
      EXPECT_EQ(a.candidates[j].predicted_gain, b.candidates[j].predicted_gain);
    }
    // The last step's model and the gain measured before it are certified at the end (exact
    // information): those may move; the others are the file's exactly.
    if (k + 2 < file.file.steps.size()) {
      EXPECT_EQ(a.cost, b.cost) << k;
      EXPECT_EQ(a.bic, b.bic) << k;
      EXPECT_EQ(a.delta_bic, b.delta_bic) << k;
      EXPECT_EQ(a.T_cam_imu, b.T_cam_imu) << k;
    }
    const auto before = StepPlotsBefore(live, static_cast<int>(k));
    const auto written = StepPlotsBefore(file, static_cast<int>(k));
    ASSERT_EQ(before.size(), written.size());
    ASSERT_EQ(before[0].plots.size(), written[0].plots.size());
    for (size_t j = 0; j < before[0].plots.size(); ++j) {
      EXPECT_EQ(before[0].plots[j].name, written[0].plots[j].name);
      ASSERT_EQ(before[0].plots[j].series.size(), written[0].plots[j].series.size());
      for (size_t i = 0; i < before[0].plots[j].series.size(); ++i) {
        const auto& y = before[0].plots[j].series[i].y;
        const auto& y_file = written[0].plots[j].series[i].y;
        ASSERT_EQ(y.size(), y_file.size()) << before[0].plots[j].name;
        // plots.json keeps 6 significant digits: the rounding moves a value by at most 5e-6 of it.
        for (size_t m = 0; m < y.size(); ++m)
          if (!(std::isnan(y[m]) && std::isnan(y_file[m])))
            ASSERT_LE(std::abs(y[m] - y_file[m]), 5e-6 * std::abs(y[m])) << before[0].plots[j].name << " point " << m;
      }
    }
    // Live, a step's "after" is the next step's model once that was tested; the last has none yet.
    EXPECT_EQ(StepPlotsAfter(live, static_cast<int>(k)).empty(), k + 1 == file.file.steps.size());
  }
  fs::remove_all(out);
}

// Cancelled at its first progress event, a job stops, says so, and leaves no output folder.
TEST_F(ViewModels, CancelledJobWritesNothing) {
  PluginRegistry registry;
  RegisterAllPlugins(&registry);
  const fs::path out = fs::temp_directory_path() / ("vical-ui-cancel-" + std::to_string(::getpid()));
  fs::remove_all(out);
  RunRequest request;
  request.kind = RunRequest::Kind::kCompare;
  request.data = Fixture("device");
  request.out = out.string();
  RunJob job(&registry, request);
  QEventLoop loop;
  bool cancelled = false, finished = false;
  QObject::connect(&job, &RunJob::Progress, &job, [&](QString stage, double, QString) {
    if (stage == "optimise" || stage == "initialise") job.Cancel();
  }, Qt::QueuedConnection);
  QObject::connect(&job, &RunJob::Cancelled, &loop, [&] { cancelled = true; loop.quit(); });
  QObject::connect(&job, &RunJob::Finished, &loop, [&] { finished = true; loop.quit(); });
  QObject::connect(&job, &RunJob::Failed, &loop, [&](QString m) { ADD_FAILURE() << m.toStdString(); loop.quit(); });
  job.Start();
  QTimer::singleShot(120000, &loop, &QEventLoop::quit);
  loop.exec();
  job.Wait();
  EXPECT_TRUE(cancelled);
  EXPECT_FALSE(finished);
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(fs::exists(out.string() + ".incomplete"));
  // The output folder must be new: an existing one is refused before anything runs.
  fs::create_directories(out);
  RunJob again(&registry, request);
  EXPECT_THROW(again.Start(), Error);
  fs::remove_all(out);
}

}  // namespace
}  // namespace vical::ui

int main(int argc, char** argv) {
  // Fonts and colours need a GUI application; the offscreen platform needs no display.
  qputenv("QT_QPA_PLATFORM", "offscreen");
  QGuiApplication app(argc, argv);
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
