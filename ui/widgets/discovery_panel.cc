#include "ui/widgets/discovery_panel.h"

#include <QComboBox>
#include <QGridLayout>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QPlainTextEdit>
#include <QScrollArea>
#include <QSplitter>
#include <QTableView>
#include <QVBoxLayout>

#include "ui/widgets/plot_widget.h"

namespace vical::ui {

DiscoveryPanel::DiscoveryPanel(QWidget* parent) : QWidget(parent) {
  auto* layout = new QVBoxLayout(this);
  title_ = new QLabel(QStringLiteral("No discovery opened: File > Open a folder written by vical discover, or run one."), this);
  title_->setWordWrap(true);
  layout->addWidget(title_);
  auto* split = new QSplitter(Qt::Vertical, this);
  auto* tables = new QSplitter(Qt::Horizontal, split);
  step_view_ = new QTableView(tables);
  step_view_->setModel(&steps_);
  step_view_->setSelectionBehavior(QAbstractItemView::SelectRows);
  step_view_->setSelectionMode(QAbstractItemView::SingleSelection);
  step_view_->horizontalHeader()->setSectionResizeMode(QHeaderView::ResizeToContents);
  step_view_->verticalHeader()->hide();
  candidate_view_ = new QTableView(tables);
  candidate_view_->setModel(&candidates_);
  candidate_view_->horizontalHeader()->setSectionResizeMode(QHeaderView::ResizeToContents);
  candidate_view_->verticalHeader()->hide();
  auto* plots_box = new QWidget(split);
  auto* plots_layout = new QVBoxLayout(plots_box);
  plots_layout->setContentsMargins(0, 0, 0, 0);
  auto* row = new QHBoxLayout;
  row->addWidget(new QLabel(QStringLiteral("Residuals of"), plots_box));
  section_ = new QComboBox(plots_box);
  section_->setToolTip(QStringLiteral("The sensor whose residual plots are shown: left the step's model, right the model after it."));
  row->addWidget(section_, 1);
  plots_layout->addLayout(row);
  auto* scroll = new QScrollArea(plots_box);
  scroll->setWidgetResizable(true);
  auto* inner = new QWidget(scroll);
  plot_grid_ = new QGridLayout(inner);
  plot_grid_->addWidget(new QLabel(QStringLiteral("<b>before: the step's model</b>"), inner), 0, 0, Qt::AlignHCenter);
  plot_grid_->addWidget(new QLabel(QStringLiteral("<b>after: the next step's model</b>"), inner), 0, 1, Qt::AlignHCenter);
  scroll->setWidget(inner);
  plots_layout->addWidget(scroll, 1);
  summary_ = new QPlainTextEdit(split);
  summary_->setReadOnly(true);
  summary_->setLineWrapMode(QPlainTextEdit::NoWrap);
  QFont mono(QStringLiteral("monospace"));
  mono.setStyleHint(QFont::TypeWriter);
  summary_->setFont(mono);
  split->setStretchFactor(0, 2);
  split->setStretchFactor(1, 4);
  split->setStretchFactor(2, 1);
  layout->addWidget(split, 1);
  connect(step_view_->selectionModel(), &QItemSelectionModel::currentRowChanged, this,
          [this](const QModelIndex& current) {
            if (current.isValid() && current.row() != candidates_.Step()) SelectStep(current.row());
          });
  connect(section_, QOverload<int>::of(&QComboBox::currentIndexChanged), this, [this] { RebuildPlots(); });
}

void DiscoveryPanel::SetDiscovery(std::unique_ptr<DiscoveryData> data) {
  steps_.SetData(nullptr);
  candidates_.SetData(nullptr);
  data_ = std::move(data);
  steps_.SetData(data_.get());
  candidates_.SetData(data_.get());
  summary_->setPlainText(data_ ? QString::fromStdString(data_->summary) : QString());
  UpdateTitle();
  SelectStep(data_ && !data_->file.steps.empty() ? 0 : -1);
}

void DiscoveryPanel::UpdateTitle() {
  if (!data_) return;
  QStringList causes;
  for (const auto& c : data_->file.causes) causes << QString::fromStdString(c);
  const QString found = causes.isEmpty() ? QStringLiteral("none") : causes.join(", ");
  if (data_->live)
    title_->setText(QStringLiteral("Running into %1: %2 steps decided so far. Accepted so far: %3. "
                                   "The plots after the latest step appear once the next step is tested.")
                        .arg(QString::fromStdString(data_->dir))
                        .arg(data_->file.steps.size())
                        .arg(found));
  else
    title_->setText(QStringLiteral("%1 steps from %2. Causes found: %3.")
                        .arg(data_->file.steps.size())
                        .arg(QString::fromStdString(data_->dir))
                        .arg(found));
}

void DiscoveryPanel::BeginLive(const QString& dir) {
  SetDiscovery(std::make_unique<DiscoveryData>(LiveDiscovery(dir.toStdString())));
  summary_->setPlainText(QStringLiteral("The diagnosis text is written when the run ends."));
}

void DiscoveryPanel::AddLiveStep(std::shared_ptr<const LiveDiscoveryStep> step) {
  if (!data_ || !data_->live || !step) return;
  const int latest = static_cast<int>(data_->file.steps.size()) - 1;
  const int selected = candidates_.Step();
  steps_.BeginAppend();
  AppendLiveStep(data_.get(), *step);
  steps_.EndAppend();
  UpdateTitle();
  // Follow the run unless an earlier step was picked; that one's "after" may have just arrived.
  SelectStep(selected == latest ? latest + 1 : selected);
}

void DiscoveryPanel::EndLive(const QString& why) {
  if (!data_ || !data_->live) return;
  title_->setText(QStringLiteral("The run into %1 ended without results (%2): the %3 steps it had decided are shown; "
                                 "nothing was written.")
                      .arg(QString::fromStdString(data_->dir), why)
                      .arg(data_->file.steps.size()));
}

void DiscoveryPanel::SelectStep(int step) {
  candidates_.SetStep(step);
  before_plots_.clear();
  after_plots_.clear();
  if (data_ && step >= 0) {
    before_plots_ = StepPlotsBefore(*data_, step);
    after_plots_ = StepPlotsAfter(*data_, step);
    step_view_->selectRow(step);
  }
  // The sections of the step's plots (the same sensors before and after).
  const QString keep = section_->currentText();
  section_->blockSignals(true);
  section_->clear();
  for (const auto& plots : {before_plots_, after_plots_})
    for (const auto& s : plots)
      for (const auto& p : s.plots) {
        // Residual plots are named "<sensor>-<what>": one section per sensor.
        const QString sensor = QString::fromStdString(p.name.substr(0, p.name.find('-')));
        if (section_->findText(sensor) < 0) section_->addItem(sensor);
      }
  const int i = section_->findText(keep);
  section_->setCurrentIndex(i >= 0 ? i : 0);
  section_->blockSignals(false);
  RebuildPlots();
}

void DiscoveryPanel::RebuildPlots() {
  for (PlotWidget* w : before_) delete w;
  for (PlotWidget* w : after_) delete w;
  before_.clear();
  after_.clear();
  const std::string sensor = section_->currentText().toStdString();
  if (sensor.empty()) return;
  auto of_sensor = [&](const std::vector<PlotSection>& sections) {
    std::vector<const Plot*> out;
    for (const auto& s : sections)
      for (const auto& p : s.plots)
        if (p.name.substr(0, p.name.find('-')) == sensor) out.push_back(&p);
    return out;
  };
  const auto before = of_sensor(before_plots_), after = of_sensor(after_plots_);
  QWidget* inner = plot_grid_->parentWidget();
  const size_t n = std::max(before.size(), after.size());
  for (size_t k = 0; k < n; ++k) {
    auto* b = new PlotWidget(inner);
    auto* a = new PlotWidget(inner);
    b->setMinimumHeight(240);
    a->setMinimumHeight(240);
    if (k < before.size()) b->SetPlot(*before[k]);
    // The same plot of the next model, found by name.
    for (const Plot* p : after)
      if (k < before.size() && p->name == before[k]->name) a->SetPlot(*p);
    if (k >= before.size() && k < after.size()) a->SetPlot(*after[k]);
    plot_grid_->addWidget(b, static_cast<int>(k) + 1, 0);
    plot_grid_->addWidget(a, static_cast<int>(k) + 1, 1);
    before_.push_back(b);
    after_.push_back(a);
  }
}

}  // namespace vical::ui
