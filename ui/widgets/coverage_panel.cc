#include "ui/widgets/coverage_panel.h"

#include <QFileInfo>
#include <algorithm>
#include <QHeaderView>
#include <QLabel>
#include <QPainter>
#include <QPlainTextEdit>
#include <QScrollArea>
#include <QSlider>
#include <QSplitter>
#include <QTableView>
#include <QVBoxLayout>

#include "ui/widgets/plot_widget.h"

namespace vical::ui {

ImageView::ImageView(QWidget* parent) : QWidget(parent) { setMinimumSize(320, 200); }

void ImageView::SetImage(QImage image, QString text) {
  image_ = std::move(image);
  text_ = std::move(text);
  update();
}

void ImageView::paintEvent(QPaintEvent*) {
  QPainter p(this);
  p.fillRect(rect(), palette().window());
  if (image_.isNull()) {
    p.drawText(rect().adjusted(8, 8, -8, -8), Qt::AlignCenter | Qt::TextWordWrap, text_);
    return;
  }
  const QSize size = image_.size().scaled(this->size(), Qt::KeepAspectRatio);
  const QRect target(QPoint((width() - size.width()) / 2, (height() - size.height()) / 2), size);
  p.setRenderHint(QPainter::SmoothPixmapTransform);
  p.drawImage(target, image_);
}

CoveragePanel::CoveragePanel(QWidget* parent) : QWidget(parent) {
  auto* layout = new QVBoxLayout(this);
  title_ = new QLabel(QStringLiteral("No coverage opened: run Detect, or File > Open a folder written by vical detect."), this);
  title_->setWordWrap(true);
  layout->addWidget(title_);
  auto* split = new QSplitter(Qt::Vertical, this);
  table_ = new QTableView(split);
  table_->setModel(&cameras_);
  table_->setSelectionBehavior(QAbstractItemView::SelectRows);
  table_->setSelectionMode(QAbstractItemView::SingleSelection);
  table_->horizontalHeader()->setSectionResizeMode(QHeaderView::ResizeToContents);
  table_->verticalHeader()->hide();
  auto* middle = new QSplitter(Qt::Horizontal, split);
  auto* scroll = new QScrollArea(middle);
  scroll->setWidgetResizable(true);
  auto* inner = new QWidget(scroll);
  plot_layout_ = new QVBoxLayout(inner);
  scroll->setWidget(inner);
  auto* overlays = new QWidget(middle);
  auto* overlay_layout = new QVBoxLayout(overlays);
  overlay_label_ = new QLabel(overlays);
  overlay_label_->setWordWrap(true);
  overlay_slider_ = new QSlider(Qt::Horizontal, overlays);
  overlay_slider_->setToolTip(QStringLiteral("The overlays the run drew (Detect with --overlays N), in time order"));
  overlay_image_ = new ImageView(overlays);
  overlay_layout->addWidget(overlay_label_);
  overlay_layout->addWidget(overlay_slider_);
  overlay_layout->addWidget(overlay_image_, 1);
  summary_ = new QPlainTextEdit(split);
  summary_->setReadOnly(true);
  summary_->setLineWrapMode(QPlainTextEdit::WidgetWidth);
  // Plots three parts, overlays two; the table and the text as small as they can be.
  middle->setSizes({840, 560});
  split->setSizes({90, 620, 130});
  layout->addWidget(split, 1);
  connect(table_->selectionModel(), &QItemSelectionModel::currentRowChanged, this, [this](const QModelIndex& current) {
    if (current.isValid() && current.row() != camera_) SelectCamera(current.row());
  });
  connect(overlay_slider_, &QSlider::valueChanged, this, [this](int i) { ShowOverlay(i); });
}

void CoveragePanel::SetCoverage(std::unique_ptr<CoverageData> data) {
  cameras_.SetData(nullptr);
  data_ = std::move(data);
  cameras_.SetData(data_.get());
  camera_ = -1;
  if (data_) {
    title_->setText(QStringLiteral("Coverage of %1 (%2 cameras) from %3; target: %4.")
                        .arg(QString::fromStdString(data_->file.dataset))
                        .arg(data_->file.cameras.size())
                        .arg(QString::fromStdString(data_->dir), QString::fromStdString(data_->file.target)));
    summary_->setPlainText(QString::fromStdString(data_->summary));
  }
  SelectCamera(data_ && !data_->file.cameras.empty() ? 0 : -1);
}

int CoveragePanel::OverlayCount() const {
  if (!data_ || camera_ < 0) return 0;
  const auto it = data_->overlays.find(data_->file.cameras[camera_].camera);
  return it == data_->overlays.end() ? 0 : static_cast<int>(it->second.size());
}

void CoveragePanel::SelectCamera(int index) {
  camera_ = index;
  for (PlotWidget* w : plots_) delete w;
  plots_.clear();
  if (data_ && index >= 0) {
    table_->selectRow(index);
    for (const Plot& p : CameraCoveragePlots(*data_, index)) {
      auto* w = new PlotWidget(plot_layout_->parentWidget());
      w->SetPlot(p);
      w->setMinimumHeight(p.heatmap ? 360 : 240);
      plot_layout_->addWidget(w);
      plots_.push_back(w);
    }
  }
  const int n = OverlayCount();
  overlay_slider_->blockSignals(true);
  overlay_slider_->setRange(0, std::max(0, n - 1));
  overlay_slider_->setValue(0);
  overlay_slider_->setEnabled(n > 1);
  overlay_slider_->blockSignals(false);
  ShowOverlay(0);
}

void CoveragePanel::ShowOverlay(int index) {
  overlay_path_.clear();
  const int n = OverlayCount();
  if (n == 0) {
    overlay_image_->SetImage({}, QStringLiteral("No overlays: run Detect with --overlays N (every N-th image drawn with its corners)."));
    overlay_label_->setText(QStringLiteral("overlays"));
    return;
  }
  index = std::clamp(index, 0, n - 1);
  overlay_path_ = QString::fromStdString(data_->overlays.at(data_->file.cameras[camera_].camera)[index]);
  QImage image(overlay_path_);
  overlay_label_->setText(QStringLiteral("overlay %1 of %2: %3 (t_ns), detected corners drawn").arg(index + 1).arg(n).arg(QFileInfo(overlay_path_).fileName()));
  overlay_image_->SetImage(std::move(image), overlay_path_ + QStringLiteral(": cannot be read as an image"));
}

}  // namespace vical::ui
