#include "ui/widgets/comparison_panel.h"

#include <QComboBox>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QPushButton>
#include <QScrollArea>
#include <QScrollBar>
#include <QSplitter>
#include <QTableView>
#include <QVBoxLayout>

#include "core/util/error.h"
#include "ui/widgets/plot_widget.h"

namespace vical::ui {

ComparisonPanel::ComparisonPanel(QWidget* parent) : QWidget(parent) {
  auto* layout = new QVBoxLayout(this);
  title_ = new QLabel(QStringLiteral("No comparison opened: File > Open a folder written by vical compare, or run one."), this);
  title_->setWordWrap(true);
  auto* top = new QHBoxLayout;
  top->addWidget(title_, 1);
  top->addWidget(new QLabel(QStringLiteral("Fit and add"), this));
  add_model_ = new QComboBox(this);
  add_model_->setToolTip(QStringLiteral("Fits this IMU model (all its effects) on the same data in the background, "
                                        "starting from the best fit's T_cam_imu and time offset, and adds it as a row"));
  top->addWidget(add_model_);
  auto* add = new QPushButton(QStringLiteral("Add"), this);
  top->addWidget(add);
  connect(add, &QPushButton::clicked, this, [this] {
    if (data_ && add_model_->currentIndex() >= 0) emit AddModelRequested(add_model_->currentText());
  });
  layout->addLayout(top);
  auto* split = new QSplitter(Qt::Vertical, this);
  fit_view_ = new QTableView(split);
  fit_view_->setModel(&fits_);
  fit_view_->setSelectionBehavior(QAbstractItemView::SelectRows);
  fit_view_->horizontalHeader()->setSectionResizeMode(QHeaderView::Interactive);
  fit_view_->verticalHeader()->hide();
  parameter_view_ = new QTableView(split);
  parameter_view_->setModel(&parameters_);
  parameter_view_->horizontalHeader()->setSectionResizeMode(QHeaderView::Stretch);
  auto* plots_box = new QWidget(split);
  auto* plots_layout = new QVBoxLayout(plots_box);
  plots_layout->setContentsMargins(0, 0, 0, 0);
  auto* row = new QHBoxLayout;
  row->addWidget(new QLabel(QStringLiteral("Plots of"), plots_box));
  section_ = new QComboBox(plots_box);
  section_->setToolTip(QStringLiteral("The sensor whose plots are shown; every checked fit is drawn in its colour."));
  row->addWidget(section_, 1);
  diff_a_ = new QComboBox(plots_box);
  diff_b_ = new QComboBox(plots_box);
  diff_a_->setToolTip(QStringLiteral("The difference section: this fit's residuals ..."));
  diff_b_->setToolTip(QStringLiteral("... minus this fit's, sample by sample"));
  row->addWidget(diff_a_);
  row->addWidget(new QLabel(QStringLiteral("minus"), plots_box));
  row->addWidget(diff_b_);
  plots_layout->addLayout(row);
  auto* scroll = new QScrollArea(plots_box);
  scroll->setWidgetResizable(true);
  auto* inner = new QWidget(scroll);
  plot_layout_ = new QVBoxLayout(inner);
  scroll->setWidget(inner);
  plots_layout->addWidget(scroll, 1);
  split->setStretchFactor(0, 1);
  split->setStretchFactor(1, 1);
  split->setStretchFactor(2, 3);
  layout->addWidget(split, 1);
  connect(&fits_, &FitTableModel::VisibilityChanged, this, [this] { RebuildPlots(); });
  connect(section_, QOverload<int>::of(&QComboBox::currentIndexChanged), this, [this] { RebuildPlots(); });
  for (QComboBox* c : {diff_a_, diff_b_})
    connect(c, QOverload<int>::of(&QComboBox::currentIndexChanged), this, [this] {
      if (section_->currentText() == QString::fromUtf8(kDifferenceSection)) RebuildPlots();
    });
}

void ComparisonPanel::SetComparison(std::unique_ptr<ComparisonData> data) {
  fits_.SetData(nullptr);
  parameters_.SetData(nullptr);
  data_ = std::move(data);
  section_->blockSignals(true);
  section_->clear();
  if (data_) {
    title_->setText(QStringLiteral("%1 fits, from %2. The lowest BIC is bold; \u0394BIC is to it (not shown for refits "
                                   "on other data).")
                        .arg(data_->fits.size())
                        .arg(QString::fromStdString(data_->dir)));
    QStringList sections;
    for (const auto& e : PlotEntries(*data_))
      if (!sections.contains(QString::fromStdString(e.section))) sections << QString::fromStdString(e.section);
    section_->addItems(sections);
    if (data_->fits.size() >= 2) section_->addItem(QString::fromUtf8(kDifferenceSection));
  }
  section_->blockSignals(false);
  for (QComboBox* c : {diff_a_, diff_b_}) {
    c->blockSignals(true);
    c->clear();
    if (data_)
      for (const auto& f : data_->fits) c->addItem(QString::fromStdString(f.label));
    c->blockSignals(false);
  }
  if (data_ && data_->fits.size() >= 2) {
    // By default the first fit against the best (or the second, where the first is the best).
    diff_a_->setCurrentIndex(data_->best == 0 ? 1 : 0);
    diff_b_->setCurrentIndex(static_cast<int>(data_->best));
  }
  fits_.SetData(data_.get());  // rebuilds the plots (VisibilityChanged)
  parameters_.SetData(data_.get());
  // Every fit's row in view; the effects column at a readable width (its tooltip has them all).
  fit_view_->resizeColumnsToContents();
  fit_view_->setColumnWidth(FitTableModel::kEffects, std::min(fit_view_->columnWidth(FitTableModel::kEffects), 280));
  const int rows = fits_.rowCount();
  fit_view_->setMinimumHeight(fit_view_->horizontalHeader()->height() + std::max(1, rows) * fit_view_->verticalHeader()->defaultSectionSize() +
                              fit_view_->horizontalScrollBar()->sizeHint().height() + 6);
}

void ComparisonPanel::SetModelChoices(const QStringList& models) {
  add_model_->clear();
  add_model_->addItems(models);
}

void ComparisonPanel::AddFit(const std::string& dir, const std::string& label, bool same_data) {
  const std::vector<bool> visible = fits_.Visible();
  const QString section = section_->currentText();
  // In place: the fits shown (with their plots) are not copied. The models let go of the data
  // while it changes; a folder that cannot be read leaves the comparison as it was.
  std::unique_ptr<ComparisonData> data = data_ ? std::move(data_) : std::make_unique<ComparisonData>();
  SetComparison(nullptr);
  if (data->dir.empty()) data->dir = dir;
  try {
    AddResultsFolder(data.get(), dir, label, same_data);  // reads the folder before it appends
  } catch (...) {
    if (!data->fits.empty()) SetComparison(std::move(data));
    for (size_t i = 0; i < visible.size(); ++i) fits_.SetVisible(static_cast<int>(i), visible[i]);
    SelectSection(section);
    throw;
  }
  SetComparison(std::move(data));
  for (size_t i = 0; i < visible.size(); ++i) fits_.SetVisible(static_cast<int>(i), visible[i]);
  SelectSection(section);
}

QStringList ComparisonPanel::Sections() const {
  QStringList s;
  for (int i = 0; i < section_->count(); ++i) s << section_->itemText(i);
  return s;
}

void ComparisonPanel::SelectSection(const QString& title) {
  const int i = section_->findText(title);
  if (i >= 0) section_->setCurrentIndex(i);
}

void ComparisonPanel::SelectDifference(int a, int b) {
  diff_a_->setCurrentIndex(a);
  diff_b_->setCurrentIndex(b);
  SelectSection(QString::fromUtf8(kDifferenceSection));
  RebuildPlots();
}

void ComparisonPanel::RebuildPlots() {
  for (PlotWidget* w : plots_) delete w;
  plots_.clear();
  if (!data_) return;
  const std::string section = section_->currentText().toStdString();
  const bool difference = section == kDifferenceSection;
  diff_a_->setVisible(difference);
  diff_b_->setVisible(difference);
  if (difference) {
    std::vector<Plot> plots;
    try {
      plots = ResidualDifferencePlots(*data_, static_cast<size_t>(std::max(0, diff_a_->currentIndex())),
                                      static_cast<size_t>(std::max(0, diff_b_->currentIndex())));
    } catch (const Error& e) {
      title_->setText(QString::fromStdString(e.what()));
    }
    for (Plot& p : plots) {
      auto* w = new PlotWidget(plot_layout_->parentWidget());
      w->setMinimumHeight(260);
      w->SetPlot(std::move(p));
      plot_layout_->addWidget(w);
      plots_.push_back(w);
    }
    return;
  }
  for (const auto& e : PlotEntries(*data_)) {
    if (e.section != section) continue;
    auto* w = new PlotWidget(plot_layout_->parentWidget());
    w->setMinimumHeight(260);
    w->SetPlot(OverlayPlot(*data_, fits_.Visible(), e.name));
    plot_layout_->addWidget(w);
    plots_.push_back(w);
  }
}

}  // namespace vical::ui
