#include "ui/widgets/frames_panel.h"

#include <QDoubleSpinBox>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QPainter>
#include <QPushButton>
#include <QSplitter>
#include <QTableView>
#include <QVBoxLayout>
#include <cmath>
#include <filesystem>

#include "core/util/error.h"
#include "ui/widgets/plot_widget.h"

namespace vical::ui {

FrameView::FrameView(QWidget* parent) : QWidget(parent) {}

void FrameView::SetFrame(const QImage& image, int width, int height, std::vector<CornerResidual> corners, const QString& title) {
  image_ = image;
  width_ = image.isNull() ? width : image.width();
  height_ = image.isNull() ? height : image.height();
  corners_ = std::move(corners);
  title_ = title;
  // The vectors magnified so that the RMS one is about 3 % of the image width, in steps of 1, 2, 5.
  double sq = 0;
  for (const auto& c : corners_) sq += c.du * c.du + c.dv * c.dv;
  const double rms = corners_.empty() ? 0 : std::sqrt(sq / corners_.size());
  scale_ = 1;
  if (rms > 0) {
    const double want = 0.03 * width_ / rms, mag = std::pow(10.0, std::floor(std::log10(want)));
    const double r = want / mag;
    scale_ = (r < 2 ? 1 : r < 5 ? 2 : 5) * mag;
  }
  update();
}

void FrameView::paintEvent(QPaintEvent*) {
  QPainter p(this);
  p.setRenderHint(QPainter::Antialiasing);
  p.fillRect(rect(), QColor(60, 60, 60));
  const int top = 3 * fontMetrics().height();
  const QRect area = rect().adjusted(4, top, -4, -4);
  const double s = std::min(area.width() / static_cast<double>(width_), area.height() / static_cast<double>(height_));
  const QRectF img(area.left(), area.top(), width_ * s, height_ * s);
  if (!image_.isNull()) p.drawImage(img, image_);
  else p.fillRect(img, QColor(150, 150, 150));
  auto at = [&](double u, double v) { return QPointF(img.left() + (u + 0.5) * s, img.top() + (v + 0.5) * s); };
  for (const auto& c : corners_) {
    const QPointF m = at(c.u, c.v), r = at(c.u + c.du, c.v + c.dv), v = at(c.u + scale_ * c.du, c.v + scale_ * c.dv);
    p.setPen(QPen(QColor(255, 200, 0), 1.2));
    p.drawLine(m, v);
    p.setPen(QPen(QColor(0, 220, 0), 1.2));
    p.drawEllipse(m, 3, 3);
    p.setPen(QPen(QColor(255, 40, 40), 1.2));
    p.drawLine(r + QPointF(-3, -3), r + QPointF(3, 3));
    p.drawLine(r + QPointF(-3, 3), r + QPointF(3, -3));
  }
  p.setPen(Qt::white);
  const int line = fontMetrics().height();
  p.drawText(QRect(4, 2, width() - 8, line), Qt::AlignLeft | Qt::AlignVCenter, title_);
  p.drawText(QRect(4, 2 + line, width() - 8, line), Qt::AlignLeft | Qt::AlignVCenter,
             QStringLiteral("green: detected, red: where the fit puts them, yellow: residual \u00d7%1%2")
                 .arg(scale_)
                 .arg(image_.isNull() ? QStringLiteral(" (no image in the dataset)") : QString()));
}

FramesPanel::FramesPanel(QWidget* parent) : QWidget(parent) {
  auto* layout = new QVBoxLayout(this);
  title_ = new QLabel(QStringLiteral("No frames: open a results folder (vical calibrate or compare writes frames.json)."), this);
  title_->setWordWrap(true);
  layout->addWidget(title_);
  auto* controls = new QHBoxLayout;
  controls->addWidget(new QLabel(QStringLiteral("Mark frames above"), this));
  threshold_ = new QDoubleSpinBox(this);
  threshold_->setRange(0, 100);
  threshold_->setDecimals(3);
  threshold_->setSingleStep(0.05);
  threshold_->setSuffix(QStringLiteral(" px"));
  threshold_->setToolTip(QStringLiteral("Reprojection RMS above which a used frame is marked to be left out"));
  controls->addWidget(threshold_);
  mark_ = new QPushButton(QStringLiteral("Mark"), this);
  clear_ = new QPushButton(QStringLiteral("Clear marks"), this);
  refit_ = new QPushButton(QStringLiteral("Refit without marked frames"), this);
  refit_->setToolTip(QStringLiteral("Calibrates again with the run's profile and data.exclude_frames; the refit is a "
                                    "new row of the comparison, the old one stays"));
  controls->addWidget(mark_);
  controls->addWidget(clear_);
  controls->addWidget(refit_);
  marks_ = new QLabel(this);
  controls->addWidget(marks_, 1);
  layout->addLayout(controls);
  auto* split = new QSplitter(Qt::Horizontal, this);
  auto* left = new QSplitter(Qt::Vertical, split);
  table_ = new QTableView(left);
  table_->setModel(&frames_);
  table_->setSelectionBehavior(QAbstractItemView::SelectRows);
  table_->setSelectionMode(QAbstractItemView::SingleSelection);
  table_->horizontalHeader()->setSectionResizeMode(QHeaderView::ResizeToContents);
  table_->horizontalHeader()->setStretchLastSection(true);
  table_->verticalHeader()->hide();
  chart_ = new PlotWidget(left);
  view_ = new FrameView(split);
  split->setStretchFactor(0, 1);
  split->setStretchFactor(1, 1);
  layout->addWidget(split, 1);
  connect(table_->selectionModel(), &QItemSelectionModel::currentRowChanged, this, [this](const QModelIndex& i) {
    if (i.isValid() && i.row() != selected_) SelectFrame(i.row());
  });
  connect(mark_, &QPushButton::clicked, this, [this] { frames_.MarkAbove(threshold_->value()); });
  connect(clear_, &QPushButton::clicked, this, [this] { frames_.ClearMarks(); });
  connect(&frames_, &FrameTableModel::MarksChanged, this, [this] {
    marks_->setText(QStringLiteral("%1 frames marked").arg(frames_.MarkedCount()));
    refit_->setEnabled(data_ && frames_.MarkedCount() > 0);
    UpdateChart();
  });
  connect(refit_, &QPushButton::clicked, this, [this] {
    if (!data_) return;
    const std::vector<int64_t> t = frames_.ExcludedTimestamps();
    const std::string path =
        (std::filesystem::path(data_->dir).parent_path() /
         (std::filesystem::path(data_->dir).filename().string() + "-without-" + std::to_string(t.size()) + "-frames.yaml"))
            .string();
    try {
      WriteExclusionProfile(*data_, t, path);
    } catch (const Error& e) {
      marks_->setText(QString::fromStdString(e.what()));
      return;
    }
    emit RefitRequested(QString::fromStdString(path), static_cast<int>(t.size()));
  });
  refit_->setEnabled(false);
}

void FramesPanel::SetFrames(std::unique_ptr<FramesData> data) {
  frames_.SetData(nullptr);
  data_ = std::move(data);
  frames_.SetData(data_.get());
  selected_ = -1;
  if (data_) {
    const auto& frames = data_->ledger.frames;
    int used = 0;
    double sum = 0;
    for (const auto& f : frames)
      if (f.used) ++used, sum += f.reprojection_px_rms;
    title_->setText(QStringLiteral("%1: %2 frames of %3 with the target, %4 used; %5 images without the target. Corner "
                                   "sigma %6 px.")
                        .arg(QString::fromStdString(data_->dir))
                        .arg(frames.size())
                        .arg(QString::fromStdString(data_->ledger.camera))
                        .arg(used)
                        .arg(data_->ledger.images_without_target)
                        .arg(data_->ledger.sigma_px, 0, 'g', 3));
    // A threshold to start from: three times the mean frame's error.
    threshold_->setValue(used ? 3 * sum / used : 1.0);
    // The first frame the fit used (the first ones are often outside the IMU's range).
    int first = frames.empty() ? -1 : 0;
    for (size_t i = 0; i < frames.size(); ++i)
      if (frames[i].used) {
        first = static_cast<int>(i);
        break;
      }
    SelectFrame(first);
  }
  UpdateChart();
}

void FramesPanel::UpdateChart() {
  if (!data_) {
    chart_->SetPlot(std::nullopt);
    return;
  }
  Plot plot;
  plot.name = "frames-reprojection";
  plot.options.title = "reprojection RMS per frame";
  plot.options.x_label = "frame";
  plot.options.y_label = "px";
  PlotSeries used{"used frames", {}, {}, {}, "#1f77b4", SeriesStyle::kSteps};
  PlotSeries marked{"marked to exclude", {}, {}, {}, "#ff7f0e", SeriesStyle::kPoints};
  PlotSeries threshold{"threshold", {}, {}, {}, "#d62728", SeriesStyle::kLine, true};
  const auto& frames = data_->ledger.frames;
  for (size_t i = 0; i < frames.size(); ++i) {
    used.x.push_back(static_cast<double>(i));
    used.y.push_back(frames[i].used ? frames[i].reprojection_px_rms : NAN);
    if (frames_.data(frames_.index(static_cast<int>(i), FrameTableModel::kExclude), Qt::UserRole).toBool())
      marked.x.push_back(static_cast<double>(i)), marked.y.push_back(frames[i].reprojection_px_rms);
  }
  threshold.x = {0, static_cast<double>(frames.size())};
  threshold.y = {threshold_->value(), threshold_->value()};
  plot.series = {used, threshold};
  if (!marked.x.empty()) plot.series.push_back(marked);
  plot.caption = "Each used frame's corner reprojection RMS (steps); gaps are frames the fit did not use; dots: frames "
                 "marked to be left out; dashed: the marking threshold.";
  chart_->SetPlot(plot);
}

void FramesPanel::SelectFrame(int row) {
  selected_ = row;
  if (!data_ || row < 0 || row >= frames_.rowCount()) {
    view_->SetFrame({}, 752, 480, {}, {});
    return;
  }
  table_->selectRow(row);
  const FrameRecord& f = data_->ledger.frames[row];
  const std::string image = FrameImagePath(*data_, f.t_ns);
  QImage img;
  if (!image.empty()) img.load(QString::fromStdString(image));
  std::vector<CornerResidual> corners = FrameCorners(*data_, f.t_ns);
  int w = data_->width, h = data_->height;
  if (w <= 0 || h <= 0)  // no camchain: the corners' extent
    for (const auto& c : corners) w = std::max(w, static_cast<int>(c.u) + 1), h = std::max(h, static_cast<int>(c.v) + 1);
  view_->SetFrame(img, std::max(w, 64), std::max(h, 48), std::move(corners),
                  QStringLiteral("frame %1, t = %2 ns, %3").arg(row).arg(f.t_ns).arg(f.used ? QStringLiteral("used")
                                                                                           : QString::fromStdString(f.reason)));
}

}  // namespace vical::ui
