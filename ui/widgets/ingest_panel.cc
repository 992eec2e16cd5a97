#include "ui/widgets/ingest_panel.h"

#include <QFormLayout>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QLineEdit>
#include <QListWidget>
#include <QPainter>
#include <QPushButton>
#include <QTableView>
#include <QVBoxLayout>
#include <cmath>

#include "core/util/error.h"
#include "ui/models/coverage_model.h"
#include "ui/widgets/plot_widget.h"
#ifdef VICAL_UI_HAVE_LCM
#include "ui/models/ingest_job.h"
#endif

namespace vical::ui {

#ifndef VICAL_UI_HAVE_LCM
class IngestJob {};
#endif

SigmaBarsWidget::SigmaBarsWidget(QWidget* parent) : QWidget(parent) {
  setToolTip(QStringLiteral("The live estimate's sigma of each quantity (largest axis); the tick is the profile's "
                            "ingest target, the bar turns green below it"));
}

void SigmaBarsWidget::SetBars(std::vector<SigmaBar> bars) {
  bars_ = std::move(bars);
  update();
}

void SigmaBarsWidget::paintEvent(QPaintEvent*) {
  QPainter p(this);
  p.fillRect(rect(), Qt::white);
  if (bars_.empty()) {
    p.setPen(Qt::gray);
    p.drawText(rect(), Qt::AlignCenter, QStringLiteral("no live estimate yet (it needs ingest.min_data_s of data)"));
    return;
  }
  const int n = static_cast<int>(bars_.size()), h = height() / n, label_w = width() / 3;
  for (int i = 0; i < n; ++i) {
    const SigmaBar& b = bars_[i];
    const QRect row(0, i * h, width(), h);
    p.setPen(Qt::black);
    p.drawText(QRect(4, row.top(), label_w - 8, h), Qt::AlignVCenter | Qt::AlignLeft, QString::fromStdString(b.label));
    const QRect bar(label_w, row.top() + h / 4, width() - label_w - 140, h / 2);
    p.setPen(QColor(180, 180, 180));
    p.drawRect(bar);
    // Full scale: twice the target, or twice the value without one.
    const double full = b.target > 0 ? 2 * b.target : (std::isfinite(b.value) ? 2 * b.value : 1);
    if (std::isfinite(b.value) && full > 0) {
      const int w = static_cast<int>(std::min(1.0, b.value / full) * bar.width());
      p.fillRect(QRect(bar.left(), bar.top(), w, bar.height()), b.target > 0 ? (b.Met() ? QColor(60, 170, 60) : QColor(230, 140, 40))
                                                                            : QColor(31, 119, 180));
    }
    if (b.target > 0) {
      const int x = bar.left() + bar.width() / 2;
      p.setPen(QPen(Qt::black, 2));
      p.drawLine(x, bar.top() - 3, x, bar.bottom() + 3);
    }
    p.setPen(Qt::black);
    p.drawText(QRect(bar.right() + 6, row.top(), 134, h), Qt::AlignVCenter | Qt::AlignLeft,
               (std::isfinite(b.value) ? QString::number(b.value, 'g', 3) : QStringLiteral("-")) + " " + QString::fromStdString(b.unit) +
                   (b.target > 0 ? QStringLiteral(" / %1").arg(b.target) : QString()));
  }
}

IngestPanel::IngestPanel(PluginRegistry* registry, QWidget* parent) : QWidget(parent), registry_(registry) {
  auto* layout = new QVBoxLayout(this);
  auto* form = new QFormLayout;
  profile_ = new QLineEdit(this);
  profile_->setPlaceholderText(QStringLiteral("an ingest profile: the rig's YAML files, ingest.url and the sigma targets"));
  out_ = new QLineEdit(this);
  out_->setPlaceholderText(QStringLiteral("a new folder for the recorded log"));
  form->addRow(QStringLiteral("Profile"), profile_);
  form->addRow(QStringLiteral("Output"), out_);
  layout->addLayout(form);
  auto* buttons = new QHBoxLayout;
  start_ = new QPushButton(QStringLiteral("Start"), this);
  stop_ = new QPushButton(QStringLiteral("Stop"), this);
  stop_calibrate_ = new QPushButton(QStringLiteral("Stop and calibrate"), this);
  for (QPushButton* b : {start_, stop_, stop_calibrate_}) buttons->addWidget(b);
  buttons->addStretch(1);
  layout->addLayout(buttons);
  state_ = new QLabel(Available() ? QStringLiteral("idle") : QStringLiteral("this build has no LCM plugin (liblcm-dev): no live ingest"), this);
  layout->addWidget(state_);
  error_ = new QLabel(this);
  error_->setWordWrap(true);
  error_->setStyleSheet(QStringLiteral("color: #b00000"));
  layout->addWidget(error_);
  table_ = new QTableView(this);
  table_->setModel(&channels_);
  table_->horizontalHeader()->setSectionResizeMode(QHeaderView::ResizeToContents);
  table_->verticalHeader()->hide();
  auto* middle = new QHBoxLayout;
  middle->addWidget(table_, 3);
  heat_layout_ = new QHBoxLayout;
  middle->addLayout(heat_layout_, 2);
  layout->addLayout(middle, 1);
  layout->addWidget(new QLabel(QStringLiteral("Live sigmas against the targets"), this));
  bars_ = new SigmaBarsWidget(this);
  bars_->setMinimumHeight(110);
  layout->addWidget(bars_);
  layout->addWidget(new QLabel(QStringLiteral("Motion hints"), this));
  hints_ = new QListWidget(this);
  hints_->setWordWrap(true);
  layout->addWidget(hints_);
  connect(start_, &QPushButton::clicked, this, [this] { Start(); });
  connect(stop_, &QPushButton::clicked, this, [this] { Stop(false); });
  connect(stop_calibrate_, &QPushButton::clicked, this, [this] { Stop(true); });
  start_->setEnabled(Available());
  stop_->setEnabled(false);
  stop_calibrate_->setEnabled(false);
}

IngestPanel::~IngestPanel() {
#ifdef VICAL_UI_HAVE_LCM
  if (job_) {
    job_->Stop();
    job_->Wait();
  }
#endif
}

bool IngestPanel::Available() {
#ifdef VICAL_UI_HAVE_LCM
  return true;
#else
  return false;
#endif
}

void IngestPanel::SetProfile(const QString& path) { profile_->setText(path); }
void IngestPanel::SetOutput(const QString& path) { out_->setText(path); }
QString IngestPanel::ErrorText() const { return error_->text(); }
QString IngestPanel::StateText() const { return state_->text(); }

bool IngestPanel::Running() const {
#ifdef VICAL_UI_HAVE_LCM
  return job_ && job_->Running();
#else
  return false;
#endif
}

bool IngestPanel::Start() {
#ifdef VICAL_UI_HAVE_LCM
  if (Running()) return false;
  error_->clear();
  hints_->clear();
  for (PlotWidget* w : heat_maps_) delete w;  // a new session's cameras start empty
  heat_maps_.clear();
  if (job_) job_->Wait();
  last_log_.clear();
  job_ = std::make_unique<IngestJob>(registry_, profile_->text().trimmed().toStdString(), out_->text().trimmed().toStdString());
  connect(job_.get(), &IngestJob::StatusChanged, this, [this] { ShowStatus(); });
  connect(job_.get(), &IngestJob::Finished, this, [this](QString log, QString reason) {
    job_->Wait();
    ShowStatus();
    state_->setText(QStringLiteral("stopped (%1); recorded: %2").arg(reason, log));
    last_log_ = log;
    start_->setEnabled(true);
    stop_->setEnabled(false);
    stop_calibrate_->setEnabled(true);  // calibrates the recording
    if (calibrate_after_)
      emit CalibrateLog(log, profile_->text().trimmed(), out_->text().trimmed() + QStringLiteral("/calibration"));
    calibrate_after_ = false;
    emit Ended();
  });
  connect(job_.get(), &IngestJob::Failed, this, [this](QString message) {
    job_->Wait();
    error_->setText(message);
    state_->setText(QStringLiteral("failed"));
    start_->setEnabled(true);
    stop_->setEnabled(false);
    stop_calibrate_->setEnabled(false);
    calibrate_after_ = false;
    emit Ended();
  });
  try {
    job_->Start();
  } catch (const std::exception& e) {
    error_->setText(QString::fromStdString(e.what()));
    return false;
  }
  state_->setText(QStringLiteral("receiving on ") + QString::fromStdString(job_->GetProfile().ingest.url));
  start_->setEnabled(false);
  stop_->setEnabled(true);
  stop_calibrate_->setEnabled(true);
  return true;
#else
  error_->setText(QStringLiteral("this build has no LCM plugin (liblcm-dev): no live ingest"));
  return false;
#endif
}

void IngestPanel::Stop(bool calibrate) {
#ifdef VICAL_UI_HAVE_LCM
  if (!Running()) {
    if (calibrate && !last_log_.isEmpty())
      emit CalibrateLog(last_log_, profile_->text().trimmed(), out_->text().trimmed() + QStringLiteral("/calibration"));
    return;
  }
  calibrate_after_ = calibrate;
  state_->setText(QStringLiteral("stopping: the log is completed"));
  job_->Stop();
#endif
}

void IngestPanel::ShowStatus() {
#ifdef VICAL_UI_HAVE_LCM
  const IngestStatus s = job_->LatestStatus();
  channels_.SetChannels(s.channels);
  // The heat maps: one widget per camera, made with the first status that has them.
  for (size_t c = 0; c < s.coverage.size(); ++c) {
    if (c >= heat_maps_.size()) {
      auto* w = new PlotWidget(this);
      w->setMinimumSize(320, 240);
      heat_layout_->addWidget(w);
      heat_maps_.push_back(w);
    }
    heat_maps_[c]->SetPlot(LiveCoveragePlot(s.coverage[c]));
  }
  if (job_->Running())
    state_->setText(QStringLiteral("receiving: %1 s, %2 messages logged (%3 MiB), %4 frames with the target, %5 images "
                                   "not detected live")
                        .arg(s.elapsed_s, 0, 'f', 1)
                        .arg(s.logged_messages)
                        .arg(s.logged_mib, 0, 'f', 1)
                        .arg(s.frames_with_target)
                        .arg(s.images_not_detected_live));
  if (s.estimate && s.estimate->ok) {
    bars_->SetBars(SigmaBars(s.estimate->sigma_translation_m, s.estimate->sigma_rotation_rad, s.estimate->sigma_timeshift_s,
                             job_->GetProfile().ingest));
    hints_->clear();
    for (const auto& h : s.estimate->hints) hints_->addItem(QString::fromStdString(h));
  } else if (s.estimate) {
    hints_->clear();
    hints_->addItem(QString::fromStdString("no estimate yet: " + s.estimate->message));
  }
#endif
}

}  // namespace vical::ui
