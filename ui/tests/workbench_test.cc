// The workbench driven as a user drives it (Qt Test, offscreen platform): check boxes, clicks,
// Cancel, failing runs, bad files, closing during a run; and its scripted mode under xvfb-run.
#include <QApplication>
#include <QDir>
#include <QElapsedTimer>
#include <QFile>
#include <QImage>
#include <QJsonDocument>
#include <QJsonObject>
#include <QProcess>
#include <QPushButton>
#include <QSlider>
#include <QLabel>
#include <QComboBox>
#include <QListWidget>
#include <QSignalSpy>
#include <QTableView>
#include <QtTest>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>

#include "plugins/all_plugins.h"
#include "core/pipeline/run_files.h"
#include "ui/models/run_job.h"
#include "ui/widgets/comparison_panel.h"
#include "ui/widgets/coverage_panel.h"
#include "ui/widgets/discovery_panel.h"
#include "ui/widgets/frames_panel.h"
#include "ui/widgets/ingest_panel.h"
#ifdef VICAL_UI_HAVE_LCM
#include <lcm/lcm-cpp.hpp>
#include <thread>

#include "plugins/lcm/publish.h"
#include "ui/models/ingest_job.h"
#endif
#include "ui/widgets/main_window.h"
#include "ui/widgets/profile_panel.h"
#include "ui/widgets/plot_widget.h"
#include "ui/widgets/run_panel.h"

namespace fs = std::filesystem;
using vical::ui::MainWindow;

namespace {

// Made by the ui_fixture test (make_fixture.sh), which ctest runs first.
QString Fixture(const QString& sub) { return QDir(QStringLiteral(VICAL_UI_FIXTURE)).filePath(sub); }

// The labels of a plot widget's series that belong to `model` (overlaid: "<model>: ...").
int SeriesOf(const vical::ui::PlotWidget* w, const std::string& model) {
  int n = 0;
  if (!w->CurrentPlot()) return 0;
  for (const auto& s : w->CurrentPlot()->series) n += s.label.rfind(model + ":", 0) == 0;
  return n;
}

// A copy of the fixture's dataset in a fresh folder.
QString CopyDataset(const QString& name) {
  const fs::path to = fs::temp_directory_path() / (name.toStdString() + "-" + std::to_string(QCoreApplication::applicationPid()));
  fs::remove_all(to);
  fs::copy(Fixture("device").toStdString(), to, fs::copy_options::recursive);
  return QString::fromStdString(to.string());
}

}  // namespace

class WorkbenchTest : public QObject {
  Q_OBJECT
  vical::PluginRegistry registry_;

 private slots:
  void initTestCase() {
    vical::RegisterAllPlugins(&registry_);
    if (!QFileInfo::exists(Fixture("discover/discovery.json")))
      QFAIL(VICAL_UI_FIXTURE " is incomplete: run through ctest (its ui_fixture test makes the data)");
  }

  // Unchecking a fit's row removes its curves from every plot; checking it brings them back.
  void TogglingAComparisonRowTogglesItsCurves() {
    MainWindow w(&registry_);
    w.resize(1400, 900);
    w.show();
    QVERIFY2(w.Open(Fixture("compare")), qPrintable(w.ErrorText()));
    auto* panel = w.Comparison();
    QCOMPARE(w.CurrentPanel(), static_cast<QWidget*>(panel));
    panel->SelectSection(QStringLiteral("Gyroscope"));
    QVERIFY(!panel->Plots().empty());
    const std::string first = panel->Data()->fits[0].fit.imu_model;
    int before = 0;
    for (auto* p : panel->Plots()) before += SeriesOf(p, first);
    QVERIFY(before > 0);
    // The user selects the first row's model cell and presses space: its check box toggles.
    QTableView* view = panel->FitView();
    view->setFocus();
    view->setCurrentIndex(panel->Fits()->index(0, vical::ui::FitTableModel::kModel));
    QTest::keyClick(view, Qt::Key_Space);
    QCOMPARE(panel->Fits()->Visible()[0], false);
    int after = 0, others = 0;
    for (auto* p : panel->Plots()) after += SeriesOf(p, first), others += SeriesOf(p, panel->Data()->fits[1].fit.imu_model);
    QCOMPARE(after, 0);
    QVERIFY(others > 0);
    QTest::keyClick(view, Qt::Key_Space);
    QCOMPARE(panel->Fits()->Visible()[0], true);
    int again = 0;
    for (auto* p : panel->Plots()) again += SeriesOf(p, first);
    QCOMPARE(again, before);
    // The difference of two fits: six plots (two sensors, three axes), each with the difference.
    panel->SelectDifference(0, 2);
    QCOMPARE(static_cast<int>(panel->Plots().size()), 6);
    for (auto* p : panel->Plots()) {
      QVERIFY(p->CurrentPlot());
      QVERIFY(p->CurrentPlot()->series.size() == 2 && p->CurrentPlot()->series[1].x.size() > 100);
    }
  }

  // Clicking a step shows its candidates and the plots of its model and of the next one.
  void SelectingADiscoveryStepUpdatesTheBeforeAndAfterPlots() {
    MainWindow w(&registry_);
    w.resize(1400, 900);
    w.show();
    QVERIFY2(w.Open(Fixture("discover")), qPrintable(w.ErrorText()));
    auto* panel = w.Discovery();
    QVERIFY(panel->Steps()->rowCount() >= 2);
    QCOMPARE(panel->SelectedStep(), 0);
    QVERIFY(!panel->Before().empty());
    const auto first_before = panel->Before().front()->CurrentPlot();
    const auto first_after = panel->After().front()->CurrentPlot();
    QVERIFY(first_before && first_after);
    QTableView* view = panel->StepView();
    const QRect row1 = view->visualRect(panel->Steps()->index(1, 0));
    QTest::mouseClick(view->viewport(), Qt::LeftButton, {}, row1.center());
    QCOMPARE(panel->SelectedStep(), 1);
    QCOMPARE(panel->Candidates()->rowCount(), static_cast<int>(panel->Data()->file.steps[1].candidates.size()));
    const auto second_before = panel->Before().front()->CurrentPlot();
    QVERIFY(second_before);
    QCOMPARE(second_before->name, first_before->name);
    // Step 2's model is step 1's model after its refit: the same residuals as step 1's after-plot.
    QCOMPARE(second_before->series.size(), first_after->series.size());
    bool same_as_after = true, differs_from_before = false;
    for (size_t k = 0; k < second_before->series.size(); ++k) {
      same_as_after &= second_before->series[k].y == first_after->series[k].y;
      differs_from_before |= k < first_before->series.size() && second_before->series[k].y != first_before->series[k].y;
    }
    QVERIFY(same_as_after);
    QVERIFY(differs_from_before);
  }

  // Clicking a frame shows its corners; marking frames above a threshold and refitting adds a row
  // to the comparison, the three fits stay.
  void FramesAreShownAndARefitWithoutSomeIsANewComparisonRow() {
    MainWindow w(&registry_);
    w.resize(1400, 900);
    w.show();
    QVERIFY2(w.Open(Fixture("compare")), qPrintable(w.ErrorText()));
    QVERIFY(w.ShowPanel("frames"));
    vical::ui::FramesPanel* frames = w.Frames();
    QVERIFY(frames->Data());
    QVERIFY(frames->Frames()->rowCount() > 100);
    // Click the 11th frame: the view shows its corners.
    QTableView* table = frames->FrameTable();
    const QModelIndex row = frames->Frames()->index(10, vical::ui::FrameTableModel::kCorners);
    table->scrollTo(row);
    QTest::mouseClick(table->viewport(), Qt::LeftButton, {}, table->visualRect(row).center());
    QCOMPARE(frames->SelectedFrame(), 10);
    const auto& f = frames->Data()->ledger.frames[10];
    QCOMPARE(frames->View()->CornerCount(), f.used ? f.corners : 0);
    QVERIFY(frames->Chart()->CurrentPlot());
    // A threshold that marks the three worst frames.
    std::vector<double> rms;
    for (const auto& x : frames->Data()->ledger.frames)
      if (x.used) rms.push_back(x.reprojection_px_rms);
    std::sort(rms.begin(), rms.end());
    QCOMPARE(frames->Frames()->MarkAbove(rms[rms.size() - 4]), 3);
    QSignalSpy ended(w.Run(), &vical::ui::RunPanel::RunEnded);
    const fs::path fit_dir(frames->Data()->dir);
    const fs::path refit = fit_dir.parent_path() / (fit_dir.filename().string() + "-without-3-frames");
    fs::remove_all(refit);
    fs::remove(refit.string() + ".yaml");
    emit frames->RefitRequested(QString(), 0);  // no profile: nothing runs, a message says why
    QVERIFY(!w.ErrorText().isEmpty());
    QVERIFY(ended.count() == 0);
    QPushButton* refit_button = nullptr;
    for (QPushButton* b : frames->findChildren<QPushButton*>())
      if (b->text().startsWith("Refit")) refit_button = b;
    QVERIFY(refit_button && refit_button->isEnabled());
    QTest::mouseClick(refit_button, Qt::LeftButton);
    QVERIFY(ended.wait(120000));
    QVERIFY2(w.Run()->ErrorText().isEmpty(), qPrintable(w.Run()->ErrorText()));
    QCOMPARE(w.Comparison()->Fits()->rowCount(), 4);
    const QString label = w.Comparison()->Fits()->data(w.Comparison()->Fits()->index(3, 0), Qt::UserRole).toString();
    QVERIFY2(label.contains("without 3 frames"), qPrintable(label));
    QVERIFY(std::isnan(w.Comparison()->Fits()->data(w.Comparison()->Fits()->index(3, vical::ui::FitTableModel::kDeltaBic),
                                                    Qt::UserRole).toDouble()));
    QVERIFY(fs::exists(refit / "results.json"));
    fs::remove_all(refit);
    fs::remove(refit.string() + ".yaml");
  }

  // Choosing an IMU model offers its effects; checking one keeps the profile valid; a model
  // without it drops it.
  void TheProfileEditorOffersTheChosenModelsEffects() {
    MainWindow w(&registry_);
    w.show();
    QVERIFY(w.ShowPanel("profile"));
    vical::ui::ProfilePanel* panel = w.ProfileEditorPanel();
    QVERIFY(panel->Valid());
    auto offered = [&](const QString& effect) -> QListWidgetItem* {
      for (int i = 0; i < panel->EffectList()->count(); ++i)
        if (panel->EffectList()->item(i)->text() == effect) return panel->EffectList()->item(i);
      return nullptr;
    };
    QVERIFY(!offered("accel-axis-displacement"));
    panel->ImuModelBox()->setCurrentIndex(panel->ImuModelBox()->findText("size-effect"));
    QListWidgetItem* item = offered("accel-axis-displacement");
    QVERIFY(item);
    item->setCheckState(Qt::Checked);
    QVERIFY2(panel->Valid(), qPrintable(panel->ValidationText()));
    QVERIFY(QString::fromStdString(panel->Editor().Yaml()).contains("accel-axis-displacement"));
    panel->ImuModelBox()->setCurrentIndex(panel->ImuModelBox()->findText("basic"));
    QVERIFY(!offered("accel-axis-displacement"));
    QVERIFY(!QString::fromStdString(panel->Editor().Yaml()).contains("accel-axis-displacement"));
    QVERIFY(panel->Valid());
  }

  // A discovery started from the run panel fills the discovery panel step by step while it runs
  // (each step's row, candidates and before-plots as soon as it is decided, the newest selected);
  // once it finishes, the panel shows the folder it wrote, with the same steps.
  void DiscoveryPanelFillsStepByStepDuringTheRun() {
    MainWindow w(&registry_);
    w.resize(1400, 900);
    w.show();
    const QString data = CopyDataset("vical-ui-live-discovery");
    QVERIFY(w.Open(data));
    const QString out = data + "-discover";
    fs::remove_all(out.toStdString());
    w.Run()->SetOutput(out);
    struct Seen {
      int rows, selected, candidates;
      bool running, live, before_plots;
    };
    std::vector<Seen> seen;
    auto* panel = w.Discovery();
    // Connected after the window's own connection: runs once the panel has taken the step.
    connect(w.Run(), &vical::ui::RunPanel::DiscoveryStepReady, this, [&](std::shared_ptr<const vical::ui::LiveDiscoveryStep>) {
      seen.push_back({panel->Steps()->rowCount(), panel->SelectedStep(), panel->Candidates()->rowCount(), w.Run()->Running(),
                      panel->Data() && panel->Data()->live, !panel->Before().empty()});
    });
    QSignalSpy ended(w.Run(), &vical::ui::RunPanel::RunEnded);
    QVERIFY(w.Run()->Start(vical::ui::RunRequest::Kind::kDiscover));
    QVERIFY(panel->Data() && panel->Data()->live);
    QCOMPARE(panel->Steps()->rowCount(), 0);
    QVERIFY(ended.wait(300000) || ended.count() == 1);
    QVERIFY2(w.Run()->ErrorText().isEmpty(), qPrintable(w.Run()->ErrorText()));
    QVERIFY(!seen.empty());
    for (size_t k = 0; k < seen.size(); ++k) {
      QCOMPARE(seen[k].rows, static_cast<int>(k) + 1);  // one row per step, as it was decided
      QCOMPARE(seen[k].selected, static_cast<int>(k));  // the newest selected
      QVERIFY(seen[k].running);                         // while the run was still going
      QVERIFY(seen[k].live);
      QVERIFY2(seen[k].before_plots, qPrintable(QStringLiteral("step %1 has no plots").arg(k + 1)));
      QVERIFY(seen[k].candidates > 0);
    }
    // Finished: the folder written, opened in the same panel with the same steps.
    QVERIFY(!panel->Data()->live);
    QCOMPARE(QString::fromStdString(panel->Data()->dir), out);
    QCOMPARE(panel->Steps()->rowCount(), static_cast<int>(seen.size()));
    QCOMPARE(w.CurrentPanel(), static_cast<QWidget*>(panel));
    qInfo("discovery: %zu steps shown live, causes %s", seen.size(),
          qPrintable(QString::fromStdString(panel->Data()->file.causes.empty() ? "none" : panel->Data()->file.causes[0])));
    fs::remove_all(out.toStdString());
    fs::remove_all(data.toStdString());
  }

  // A cancelled discovery keeps the steps it had shown, says the run wrote nothing.
  void CancelledDiscoveryKeepsTheStepsShown() {
    MainWindow w(&registry_);
    w.show();
    const QString data = CopyDataset("vical-ui-cancel-discovery");
    QVERIFY(w.Open(data));
    const QString out = data + "-discover";
    fs::remove_all(out.toStdString());
    w.Run()->SetOutput(out);
    connect(w.Run(), &vical::ui::RunPanel::DiscoveryStepReady, this,
            [&](std::shared_ptr<const vical::ui::LiveDiscoveryStep>) { w.Run()->Cancel(); });
    QSignalSpy ended(w.Run(), &vical::ui::RunPanel::RunEnded);
    QVERIFY(w.Run()->Start(vical::ui::RunRequest::Kind::kDiscover));
    QVERIFY(ended.wait(300000) || ended.count() == 1);
    QVERIFY(w.Discovery()->Data() && w.Discovery()->Data()->live);
    QCOMPARE(w.Discovery()->Steps()->rowCount(), 1);
    QString title;
    for (QLabel* l : w.Discovery()->findChildren<QLabel*>())
      if (l->text().contains("ended without results")) title = l->text();
    QVERIFY2(!title.isEmpty(), "the discovery panel says the run ended without results");
    QVERIFY(!QFileInfo::exists(out));
    fs::remove_all(data.toStdString());
  }

  // The coverage panel on a `vical detect` folder: its camera row, heat map and histograms, the
  // overlays the run drew; Detect from the run panel with --overlays opens its own output there.
  void CoveragePanelShowsDetectOutputsAndDetectWithOverlaysOpensThere() {
    MainWindow w(&registry_);
    w.resize(1400, 900);
    w.show();
    QVERIFY2(w.Open(Fixture("rendered-detect")), qPrintable(w.ErrorText()));
    auto* panel = w.Coverage();
    QCOMPARE(w.CurrentPanel(), static_cast<QWidget*>(panel));
    QCOMPARE(panel->Cameras()->rowCount(), 1);
    QVERIFY(panel->Plots().size() >= 2);
    QVERIFY(panel->Plots()[0]->CurrentPlot() && panel->Plots()[0]->CurrentPlot()->heatmap);
    const int overlays = panel->OverlayCount();
    QVERIFY(overlays > 2);
    const QString first = panel->OverlayPath();
    QVERIFY(QFileInfo::exists(first));
    auto* slider = panel->findChild<QSlider*>();
    QVERIFY(slider);
    slider->setValue(overlays - 1);
    QVERIFY(panel->OverlayPath() != first);
    QVERIFY(QFileInfo::exists(panel->OverlayPath()));

    // Detect with "--overlays 20" set in the run panel.
    const QString out = QString::fromStdString((fs::temp_directory_path() / ("vical-ui-detect-" + std::to_string(QCoreApplication::applicationPid()))).string());
    fs::remove_all(out.toStdString());
    w.Run()->SetDataset(Fixture("rendered"));
    w.Run()->SetOutput(out);
    w.Run()->SetDetectOption("--overlays", "20");
    QSignalSpy ended(w.Run(), &vical::ui::RunPanel::RunEnded);
    QVERIFY(w.Run()->Start(vical::ui::RunRequest::Kind::kDetect));
    QVERIFY(ended.wait(120000) || ended.count() == 1);
    QVERIFY2(w.Run()->ErrorText().isEmpty(), qPrintable(w.Run()->ErrorText()));
    QCOMPARE(w.CurrentPanel(), static_cast<QWidget*>(panel));
    QCOMPARE(QString::fromStdString(panel->Data()->dir), out);
    const int frames = panel->Data()->file.cameras[0].frames;
    QCOMPARE(panel->OverlayCount(), (frames + 19) / 20);
    fs::remove_all(out.toStdString());
  }

  // Live ingest over LCM (memq://, one process): the simulated device published into the panel's
  // session shows per-channel rates and a live estimate against the targets; Stop and calibrate
  // records the log and calibrates it (a results folder, opened as a comparison of one fit).
  void LiveIngestShowsTheStreamAndCalibratesTheLog() {
#ifndef VICAL_UI_HAVE_LCM
    QSKIP("this build has no LCM plugin");
#else
    const fs::path tmp = fs::temp_directory_path() / ("vical-ui-ingest-" + std::to_string(QCoreApplication::applicationPid()));
    fs::remove_all(tmp);
    fs::create_directories(tmp);
    const std::string device = Fixture("device").toStdString();
    const std::string profile = (tmp / "ingest.yaml").string();
    std::ofstream(profile) << "schema_version: 1\ndata:\n  camchain: " << device << "/camchain.yaml\n  imu: " << device
                           << "/imu.yaml\n  target: " << device << "/target.yaml\ningest:\n  url: \"memq://\"\n"
                           << "  estimate_every_s: 2\n  min_data_s: 3\n  target_sigma_translation_mm: 0.001\n"
                           << "  target_sigma_rotation_deg: 0.0001\n  target_sigma_timeshift_ms: 0.0001\n";
    MainWindow w(&registry_);
    w.resize(1400, 900);
    w.show();
    QVERIFY(w.ShowPanel("ingest"));
    vical::ui::IngestPanel* panel = w.Ingest();
    panel->SetProfile(QString::fromStdString(profile));
    panel->SetOutput(QString::fromStdString((tmp / "session").string()));
    QVERIFY2(panel->Start(), qPrintable(panel->ErrorText()));
    QTRY_VERIFY_WITH_TIMEOUT(panel->Job()->Listening(), 10000);
    vical::PublishStats sent;
    std::thread publisher([&] {
      vical::PublishOptions o;
      o.speed = 10;
      sent = vical::PublishAslFolder(device, registry_, o, [&](const std::string& ch, int64_t, const void* data, int size) {
        panel->Job()->Lcm()->publish(ch, data, static_cast<unsigned>(size));
      });
    });
    while (!publisher.joinable()) QTest::qWait(10);
    // The window stays responsive while the stream arrives: the status shows up as it comes.
    QTRY_VERIFY_WITH_TIMEOUT(panel->Channels()->rowCount() >= 2, 20000);
    publisher.join();
    const long expected = sent.imu + sent.images + sent.corners;
    QTRY_VERIFY_WITH_TIMEOUT(panel->Job()->LatestStatus().logged_messages >= expected, 30000);
    QTRY_VERIFY_WITH_TIMEOUT(!panel->Bars()->Bars().empty(), 60000);
    QVERIFY2(panel->Running(), "targets this small are never met: the session runs until stopped");
    for (const auto& b : panel->Bars()->Bars()) {
      QVERIFY2(std::isfinite(b.value) && b.value > 0, b.label.c_str());
      QVERIFY(b.target > 0);
    }
    double rate = 0;
    for (int r = 0; r < panel->Channels()->rowCount(); ++r)
      rate = std::max(rate, panel->Channels()->data(panel->Channels()->index(r, vical::ui::ChannelTableModel::kRate), Qt::UserRole).toDouble());
    qInfo("ingest: %ld messages, fastest channel %.1f Hz, live translation sigma %.3g mm", expected, rate,
          panel->Bars()->Bars()[0].value);
    QVERIFY(rate > 100);  // the IMU's 200 Hz
    // The coverage heat map filled as the frames arrived: once everything is logged it is the heat
    // map `vical detect` finds on the same recording, cell by cell.
    {
      const vical::IngestStatus st = panel->Job()->LatestStatus();
      QCOMPARE(st.coverage.size(), size_t(1));
      QCOMPARE(panel->HeatMaps().size(), size_t(1));
      QVERIFY(panel->HeatMaps()[0]->CurrentPlot() && panel->HeatMaps()[0]->CurrentPlot()->heatmap);
      const fs::path detected = tmp / "detect";
      vical::ui::RunRequest detect;
      detect.kind = vical::ui::RunRequest::Kind::kDetect;
      detect.data = device;
      fs::create_directories(detected);
      vical::ui::ExecuteRun(detect, &registry_, {}, detected.string());
      const vical::CoverageFile offline = vical::ReadCoverageJson((detected / "coverage.json").string());
      QCOMPARE(offline.cameras.size(), size_t(1));
      QCOMPARE(st.coverage[0].cols, offline.cameras[0].heat_cols);
      QCOMPARE(st.coverage[0].rows, offline.cameras[0].heat_rows);
      QCOMPARE(st.coverage[0].corners, offline.cameras[0].corners);
      QVERIFY(st.coverage[0].counts == offline.cameras[0].heat);
      qInfo("ingest heat map: %ld corners in %d frames, the same cells as vical detect's", st.coverage[0].corners,
            st.coverage[0].frames_with_target);
    }
    QSignalSpy ran(w.Run(), &vical::ui::RunPanel::RunEnded);
    QPushButton* stop_calibrate = nullptr;
    for (QPushButton* b : panel->findChildren<QPushButton*>())
      if (b->text() == "Stop and calibrate") stop_calibrate = b;
    QVERIFY(stop_calibrate);
    QSignalSpy ended(panel, &vical::ui::IngestPanel::Ended);
    QTest::mouseClick(stop_calibrate, Qt::LeftButton);
    QVERIFY2(ended.wait(30000) || ended.count() == 1, qPrintable(panel->StateText()));
    QVERIFY2(ran.wait(120000) || ran.count() == 1,
             qPrintable(panel->StateText() + " | " + w.ErrorText() + " | " + w.Run()->StageText() + " | " + w.Run()->ErrorText()));
    QVERIFY2(w.Run()->ErrorText().isEmpty(), qPrintable(w.Run()->ErrorText()));
    QVERIFY(fs::exists(tmp / "session" / "calibration" / "results.json"));
    QCOMPARE(w.Comparison()->Fits()->rowCount(), 1);
    fs::remove_all(tmp);
#endif
  }

  // "Fit and add" fits another model on the same data in the background, warm-started from the
  // best fit; it becomes a row compared with the others (its BIC and DeltaBIC), at the optimum the
  // comparison reached for that model from its own start.
  void AddingAModelFitsItOnTheSameDataAsANewRow() {
    MainWindow w(&registry_);
    w.resize(1400, 900);
    w.show();
    QVERIFY2(w.Open(Fixture("compare/basic")), qPrintable(w.ErrorText()));
    QCOMPARE(w.Comparison()->Fits()->rowCount(), 1);
    const fs::path added = fs::path(Fixture("compare/basic").toStdString() + "-intrinsic");
    fs::remove_all(added);
    fs::remove(added.string() + ".yaml");
    QSignalSpy ended(w.Run(), &vical::ui::RunPanel::RunEnded);
    QVERIFY2(w.AddModel("intrinsic"), qPrintable(w.ErrorText()));
    QVERIFY(ended.wait(120000));
    QVERIFY2(w.Run()->ErrorText().isEmpty(), qPrintable(w.Run()->ErrorText()));
    auto* fits = w.Comparison()->Fits();
    QCOMPARE(fits->rowCount(), 2);
    QCOMPARE(fits->data(fits->index(1, 0), Qt::UserRole).toString(), QStringLiteral("intrinsic"));
    const double bic_basic = fits->data(fits->index(0, vical::ui::FitTableModel::kBic), Qt::UserRole).toDouble();
    const double bic_intrinsic = fits->data(fits->index(1, vical::ui::FitTableModel::kBic), Qt::UserRole).toDouble();
    // The device's 2.7 % gyroscope scale error: intrinsic is far better by BIC, and both rows compare.
    QVERIFY(bic_intrinsic < bic_basic - 100);
    QVERIFY(std::isfinite(fits->data(fits->index(0, vical::ui::FitTableModel::kDeltaBic), Qt::UserRole).toDouble()));
    QCOMPARE(w.Comparison()->Data()->best, size_t(1));
    // The same optimum as the comparison's own intrinsic fit, to well within its sigma.
    const vical::ui::ComparisonData reference = vical::ui::LoadComparison(Fixture("compare").toStdString());
    const auto& a = w.Comparison()->Data()->fits[1].fit;
    const vical::ComparedFit* b = nullptr;
    for (const auto& f : reference.fits)
      if (f.fit.imu_model == "intrinsic") b = &f.fit;
    QVERIFY(b);
    for (int k = 0; k < 3; ++k)
      QVERIFY2(std::abs(a.T_cam_imu(k, 3) - b->T_cam_imu(k, 3)) < 0.1 * b->sigma_translation_m[k], qPrintable(QString::number(k)));
    QVERIFY(std::abs(a.timeshift_cam_imu_s - b->timeshift_cam_imu_s) < 0.1 * b->sigma_timeshift_s);
    fs::remove_all(added);
    fs::remove(added.string() + ".yaml");
  }

  // Cancel during a EuRoC calibration: control returns within 2 s and no results folder is written.
  void CancelDuringAnEurocCalibration() {
    const QString euroc = QStringLiteral(VICAL_SHARED_DATA "/euroc-imu-april");
    if (!QFileInfo::exists(euroc)) QSKIP("../shared/data/euroc-imu-april is absent");
    MainWindow w(&registry_);
    w.show();
    const fs::path out = fs::temp_directory_path() / ("vical-ui-euroc-" + std::to_string(QCoreApplication::applicationPid()));
    fs::remove_all(out);
    QVERIFY2(w.Open(euroc), qPrintable(w.ErrorText()));
    w.Run()->SetOutput(QString::fromStdString(out.string()));
    QVERIFY2(w.Run()->Start(vical::ui::RunRequest::Kind::kCalibrate), qPrintable(w.Run()->ErrorText()));
    // Into the optimisation (or whatever stage it reached after a few seconds).
    QSignalSpy progress(w.Run()->Job(), &vical::ui::RunJob::Progress);
    QTRY_VERIFY_WITH_TIMEOUT(w.Run()->StageText().startsWith("optimise") || !w.Run()->Running(), 120000);
    QVERIFY2(w.Run()->Running(), "the calibration ended before it could be cancelled");
    QSignalSpy ended(w.Run(), &vical::ui::RunPanel::RunEnded);
    QElapsedTimer timer;
    timer.start();
    w.Run()->Cancel();
    QVERIFY(ended.wait(5000) || ended.count() == 1);
    const qint64 ms = timer.elapsed();
    qInfo("cancel returned control after %lld ms (stage: %s)", static_cast<long long>(ms), qPrintable(w.Run()->StageText()));
    QVERIFY2(ms < 2000, qPrintable(QStringLiteral("cancel took %1 ms").arg(ms)));
    QVERIFY(w.Run()->StageText().startsWith("cancelled"));
    QVERIFY(!fs::exists(out));
    QVERIFY(!fs::exists(out.string() + ".incomplete"));
  }

  // A dataset whose imu.yaml lacks a key: the error names the file and the key; the window stays
  // usable (it opens and shows a comparison afterwards).
  void AFailingRunShowsTheFileAndTheKey() {
    const QString data = CopyDataset("vical-ui-missing-key");
    const std::string yaml = (fs::path(data.toStdString()) / "imu.yaml").string();
    std::ifstream in(yaml);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    in.close();
    text = std::regex_replace(text, std::regex("accelerometer_noise_density[^\n]*\n"), "");
    std::ofstream(yaml) << text;
    MainWindow w(&registry_);
    w.show();
    QVERIFY(w.Open(data));
    w.Run()->SetOutput(data + "-out");
    QSignalSpy ended(w.Run(), &vical::ui::RunPanel::RunEnded);
    QVERIFY(w.Run()->Start(vical::ui::RunRequest::Kind::kCalibrate));
    QVERIFY(ended.wait(60000));
    const QString error = w.Run()->ErrorText();
    qInfo("error shown: %s", qPrintable(error));
    QVERIFY2(error.contains("imu.yaml") && error.contains("accelerometer_noise_density"), qPrintable(error));
    QVERIFY(!QFileInfo::exists(data + "-out"));
    QVERIFY2(w.Open(Fixture("compare")), qPrintable(w.ErrorText()));
    QCOMPARE(w.Comparison()->Fits()->rowCount(), 3);
    fs::remove_all(data.toStdString());
  }

  // Bad input is a message in the window, never a crash, and what the panels showed stays.
  void BadInputIsAMessageAndTheWindowKeepsItsContent() {
    MainWindow w(&registry_);
    w.show();
    QVERIFY(w.Open(Fixture("compare")));
    const fs::path tmp = fs::temp_directory_path() / ("vical-ui-bad-" + std::to_string(QCoreApplication::applicationPid()));
    fs::remove_all(tmp);
    fs::create_directories(tmp / "not-a-dataset");
    std::ofstream(tmp / "not-a-dataset" / "notes.txt") << "hello";
    QVERIFY(!w.Open(QString::fromStdString((tmp / "not-a-dataset").string())));
    QVERIFY2(w.ErrorText().contains("not a dataset, profile or vical output folder"), qPrintable(w.ErrorText()));
    // A corrupt results.json.
    fs::create_directories(tmp / "corrupt");
    std::ifstream in(Fixture("compare/basic/results.json").toStdString());
    const std::string good((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream((tmp / "corrupt" / "results.json").string()) << good.substr(0, good.size() / 2);
    QVERIFY(!w.Open(QString::fromStdString((tmp / "corrupt").string())));
    QVERIFY2(w.ErrorText().contains("results.json") && w.ErrorText().contains("not valid JSON"), qPrintable(w.ErrorText()));
    // A coverage.json whose heat map does not fill its grid (a count removed by hand).
    fs::create_directories(tmp / "bad-coverage");
    {
      std::ifstream c(Fixture("rendered-detect/coverage.json").toStdString());
      std::string text((std::istreambuf_iterator<char>(c)), std::istreambuf_iterator<char>());
      const size_t at = text.find("\"corners\": [");
      QVERIFY(at != std::string::npos);
      const size_t first = text.find_first_of("0123456789", at + 12);
      const size_t comma = text.find(',', first);
      text.erase(first, comma - first + 1);  // the first count and its comma
      std::ofstream((tmp / "bad-coverage" / "coverage.json").string()) << text;
    }
    QVERIFY(!w.Open(QString::fromStdString((tmp / "bad-coverage").string())));
    QVERIFY2(w.ErrorText().contains("coverage.json") && w.ErrorText().contains("/cameras/0/heat_map/corners") &&
                 w.ErrorText().contains("cols x rows"),
             qPrintable(w.ErrorText()));
    // A profile naming an IMU model that is not registered.
    std::ofstream((tmp / "profile.yaml").string()) << "schema_version: 1\nmodel:\n  imu_model: no-such-model\n";
    QVERIFY(!w.Open(QString::fromStdString((tmp / "profile.yaml").string())));
    QVERIFY2(w.ErrorText().contains("no-such-model") && w.ErrorText().contains("size-effect"), qPrintable(w.ErrorText()));
    // The comparison opened first is still shown.
    QCOMPARE(w.Comparison()->Fits()->rowCount(), 3);
    QVERIFY(!w.Comparison()->Plots().empty());
    fs::remove_all(tmp);
  }

  // Closing the window while a run goes stops the run cleanly and writes nothing.
  void ClosingTheWindowDuringARunStopsIt() {
    const fs::path out = fs::temp_directory_path() / ("vical-ui-close-" + std::to_string(QCoreApplication::applicationPid()));
    fs::remove_all(out);
    auto w = std::make_unique<MainWindow>(&registry_);
    w->show();
    QVERIFY(w->Open(Fixture("device")));
    w->Run()->SetOutput(QString::fromStdString(out.string()));
    QVERIFY(w->Run()->Start(vical::ui::RunRequest::Kind::kCompare));
    QTRY_VERIFY_WITH_TIMEOUT(w->Run()->StageText().startsWith("optimise"), 60000);
    QElapsedTimer timer;
    timer.start();
    QVERIFY(w->close());
    qInfo("closed during the run after %lld ms", static_cast<long long>(timer.elapsed()));
    QVERIFY(!w->Run()->Running());
    w.reset();
    QVERIFY(!fs::exists(out));
    QVERIFY(!fs::exists(out.string() + ".incomplete"));
  }

  // The scripted mode under xvfb-run: each panel rendered with real content, saved as an artefact.
  void ScreenshotsOfEveryPanelShowRealContent() {
    const QString xvfb = QStandardPaths::findExecutable(QStringLiteral("xvfb-run"));
    QVERIFY2(!xvfb.isEmpty(), "xvfb-run not found: scripts/install-deps.sh gui installs it");
    QDir().mkpath(QStringLiteral(VICAL_SCREENSHOT_DIR));
    struct Shot {
      QString open, panel;
      int rows;
    };
    const int steps = static_cast<int>(QJsonDocument::fromJson([] {
                                         QFile f(Fixture("discover/discovery.json"));
                                         f.open(QIODevice::ReadOnly);
                                         return f.readAll();
                                       }())
                                           .object()["steps"]
                                           .toArray()
                                           .size());
    int frames = 0;
    {
      QFile f(Fixture("compare/basic/frames.json"));
      QVERIFY(f.open(QIODevice::ReadOnly));
      frames = QJsonDocument::fromJson(f.readAll()).object()["frames"].toArray().size();
    }
    // The comparison opens the best fit's frames (its lowest BIC: size-effect on this device).
    int best_frames = 0;
    {
      QFile f(Fixture("compare/size-effect/frames.json"));
      QVERIFY(f.open(QIODevice::ReadOnly));
      best_frames = QJsonDocument::fromJson(f.readAll()).object()["frames"].toArray().size();
    }
    QVERIFY(frames > 0);
    std::vector<QImage> views;  // the 3D view from two camera poses
    std::vector<Shot> shots = {Shot{Fixture("compare"), "comparison", 3}, Shot{Fixture("discover"), "discovery", steps},
                               Shot{Fixture("compare"), "frames", best_frames}, Shot{Fixture("compare"), "3d", -1},
                               Shot{Fixture("compare"), "3d-turned", -1}, Shot{Fixture("compare"), "3d-again", -1},
                               Shot{Fixture("device"), "run", -1}, Shot{Fixture("device"), "profile", -1}, Shot{Fixture("device"), "ingest", -1},
                               Shot{Fixture("rendered-detect"), "coverage", 1}};
    // EuRoC's, where the fixture could make them: every panel on real data.
    const bool euroc = QFileInfo::exists(Fixture("euroc-discover/discovery.json"));
    if (euroc) {
      QFile d(Fixture("euroc-discover/discovery.json"));
      QVERIFY(d.open(QIODevice::ReadOnly));
      const int euroc_steps = QJsonDocument::fromJson(d.readAll()).object()["steps"].toArray().size();
      for (const Shot& e : {Shot{Fixture("euroc-compare"), "comparison", 3}, Shot{Fixture("euroc-discover"), "discovery", euroc_steps},
                            Shot{Fixture("euroc-compare"), "frames", -1}, Shot{Fixture("euroc-compare"), "3d", -1},
                            Shot{QStringLiteral(VICAL_SOURCE_DIR "/profiles/euroc.yaml"), "profile", -1},
                            Shot{QStringLiteral(VICAL_SHARED_DATA "/euroc-imu-april"), "run", -1},
                            Shot{QStringLiteral(VICAL_SOURCE_DIR "/profiles/euroc.yaml"), "ingest", -1},
                            Shot{Fixture("euroc-detect"), "coverage", 1}})
        shots.push_back(e);
    } else {
      qInfo("no EuRoC fixture (../shared/data absent): its screenshots are skipped");
    }
    for (const Shot& s : shots) {
      const bool real = s.open.contains("euroc");
      const QString png = QDir(QStringLiteral(VICAL_SCREENSHOT_DIR))
                            .filePath((real ? "euroc-" : s.open.contains("rendered") ? "sim-rendered-" : "sim-size-effect-") + s.panel + ".png");
      QFile::remove(png);
      QProcess p;
      QProcessEnvironment env = QProcessEnvironment::systemEnvironment();
      env.insert("QT_QPA_PLATFORM", "xcb");  // a real X server (Xvfb), as the VTK view will need
      p.setProcessEnvironment(env);
      const bool turned = s.panel == "3d-turned";
      QStringList args = {"-a", VICAL_GUI_BINARY, "--open", s.open, "--panel", s.panel.startsWith("3d") ? QStringLiteral("3d") : s.panel,
                          "--screenshot", png, "--size", "1400x900"};
      if (turned) args << "--camera-azimuth" << "60";
      p.start(xvfb, args);
      QVERIFY(p.waitForFinished(120000));
      QVERIFY2(p.exitCode() == 0, qPrintable(p.readAllStandardError()));
      QImage image(png);
      QVERIFY2(!image.isNull(), qPrintable(png));
      QCOMPARE(image.width(), 1400);
      // Real content: many colours (text, tables, curves), not a blank or single-colour window.
      std::set<QRgb> colours;
      for (int y = 0; y < image.height(); y += 3)
        for (int x = 0; x < image.width(); x += 3) colours.insert(image.pixel(x, y));
      qInfo("%s: %zu colours", qPrintable(png), colours.size());
      QVERIFY2(colours.size() > 50, qPrintable(QStringLiteral("%1: only %2 colours").arg(png).arg(colours.size())));
      QFile info(png + ".json");
      QVERIFY(info.open(QIODevice::ReadOnly));
      const QJsonObject o = QJsonDocument::fromJson(info.readAll()).object();
      QCOMPARE(o["panel"].toString(), s.panel.startsWith("3d") ? QStringLiteral("3d") : s.panel);
      QCOMPARE(o["error"].toString(), QString());
      if (s.rows >= 0) QCOMPARE(o["table_rows"].toInt(), s.rows);
      if (s.panel == "comparison" || s.panel == "discovery" || s.panel == "coverage") QVERIFY(o["plots"].toInt() > 0);
      if (s.panel == "coverage" && !real) QVERIFY(o["overlays"].toInt() > 0);
      if (s.panel == "frames") QVERIFY(o["frame_corners"].toInt() > 0);
      if (s.panel == "profile") QVERIFY2(o["valid"].toBool(), qPrintable(o["validation"].toString()));
      if (s.panel.startsWith("3d") && real) {
        QCOMPARE(o["target_points"].toInt(), 144);  // EuRoC's aprilgrid: 6 x 6 tags
        QVERIFY(o["trajectory_points"].toInt() > 100);
      }
      if (s.panel.startsWith("3d") && !real) {
        QCOMPARE(o["target_points"].toInt(), 144);
        QCOMPARE(o["frames"].toInt(), 4);  // the IMU, the best fit's camera, two ghosts
        QCOMPARE(o["axes"].toInt(), 3);
        QVERIFY(o["trajectory_points"].toInt() > 100);
        views.push_back(image);
      }
    }
    // The VTK view differs between the two camera poses, and not between two renderings of the
    // same pose (so the difference is the pose's, not noise). The scene is sparse (points and
    // lines on white): about 1 % of the window's pixels change.
    QCOMPARE(views.size(), size_t(3));  // the simulated device's three
    auto changed = [&](const QImage& a, const QImage& b) {
      long n = 0;
      for (int y = 0; y < a.height(); ++y)
        for (int x = 0; x < a.width(); ++x) n += a.pixel(x, y) != b.pixel(x, y);
      return n;
    };
    const long turned = changed(views[0], views[1]), again = changed(views[0], views[2]);
    const long total = static_cast<long>(views[0].width()) * views[0].height();
    qInfo("3D view: %ld pixels (%.2f %%) differ between the two camera poses, %ld between two renderings of one",
          turned, 100.0 * turned / total, again);
    QVERIFY(turned > total / 500);
    QVERIFY(again * 20 < turned);
  }
};

QTEST_MAIN(WorkbenchTest)
#include "workbench_test.moc"
