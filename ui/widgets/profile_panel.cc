#include "ui/widgets/profile_panel.h"

#include <QCheckBox>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QFileDialog>
#include <QFormLayout>
#include <QHBoxLayout>
#include <QLabel>
#include <QLineEdit>
#include <QListWidget>
#include <QPlainTextEdit>
#include <QPushButton>
#include <QSplitter>
#include <QVBoxLayout>

#include "core/util/error.h"

namespace vical::ui {

namespace {

void Fill(QComboBox* box, const std::vector<PluginChoice>& choices) {
  box->clear();
  for (const auto& c : choices) {
    box->addItem(QString::fromStdString(c.name));
    box->setItemData(box->count() - 1,
                     QString::fromStdString(c.description + (c.origin == "built-in" ? "" : " (" + c.origin + ")")),
                     Qt::ToolTipRole);
  }
}

void Select(QComboBox* box, const std::string& name) {
  int i = box->findText(QString::fromStdString(name));
  if (i < 0) {  // a name the registry does not have: shown, and Validate says so
    box->addItem(QString::fromStdString(name));
    i = box->count() - 1;
  }
  box->setCurrentIndex(i);
}

}  // namespace

ProfilePanel::ProfilePanel(PluginRegistry* registry, QWidget* parent) : QWidget(parent), editor_(registry) {
  auto* layout = new QHBoxLayout(this);
  auto* split = new QSplitter(Qt::Horizontal, this);
  auto* left = new QWidget(split);
  auto* form = new QFormLayout(left);
  data_ = new QLineEdit(left);
  data_->setPlaceholderText(QStringLiteral("dataset folder or file (empty: given with --data)"));
  source_ = new QComboBox(left);
  camera_ = new QLineEdit(QStringLiteral("cam0"), left);
  imu_model_ = new QComboBox(left);
  imu_description_ = new QLabel(left);
  imu_description_->setWordWrap(true);
  camera_error_ = new QComboBox(left);
  error_description_ = new QLabel(left);
  error_description_->setWordWrap(true);
  effects_ = new QListWidget(left);
  effects_->setToolTip(QStringLiteral("The effects the chosen IMU model and camera error can estimate (model.effects)"));
  sigma_ = new QDoubleSpinBox(left);
  sigma_->setRange(0, 100);
  sigma_->setDecimals(3);
  sigma_->setSingleStep(0.1);
  sigma_->setSpecialValueText(QStringLiteral("default"));
  sigma_->setSuffix(QStringLiteral(" px"));
  sigma_->setToolTip(QStringLiteral("estimation.reprojection_sigma_px: the corner noise; 'default' leaves the key out"));
  form->addRow(QStringLiteral("data.path"), data_);
  form->addRow(QStringLiteral("data.source"), source_);
  form->addRow(QStringLiteral("data.camera"), camera_);
  form->addRow(QStringLiteral("model.imu_model"), imu_model_);
  form->addRow(QString(), imu_description_);
  form->addRow(QStringLiteral("model.camera_error"), camera_error_);
  form->addRow(QString(), error_description_);
  form->addRow(QStringLiteral("model.effects"), effects_);
  form->addRow(QStringLiteral("reprojection sigma"), sigma_);
  validation_ = new QLabel(left);
  validation_->setWordWrap(true);
  validation_->setTextInteractionFlags(Qt::TextSelectableByMouse);
  form->addRow(validation_);
  auto* buttons = new QHBoxLayout;
  save_ = new QPushButton(QStringLiteral("Save\u2026"), left);
  use_ = new QPushButton(QStringLiteral("Use for the run"), left);
  use_->setToolTip(QStringLiteral("Saves the profile and puts it in the run panel"));
  buttons->addWidget(save_);
  buttons->addWidget(use_);
  form->addRow(buttons);
  auto* right = new QSplitter(Qt::Vertical, split);
  yaml_ = new QPlainTextEdit(right);
  yaml_->setReadOnly(true);
  yaml_->setToolTip(QStringLiteral("The profile as it will be saved"));
  effective_ = new QPlainTextEdit(right);
  effective_->setReadOnly(true);
  effective_->setToolTip(QStringLiteral("Every value in effect, defaults included (vical profile check prints the same)"));
  QFont mono(QStringLiteral("monospace"));
  mono.setStyleHint(QFont::TypeWriter);
  yaml_->setFont(mono);
  effective_->setFont(mono);
  layout->addWidget(split);
  Fill(source_, editor_.Choices(PluginKind::kDataSource));
  Fill(imu_model_, editor_.Choices(PluginKind::kImuModel));
  Fill(camera_error_, editor_.Choices(PluginKind::kCameraError));
  for (QComboBox* b : {source_, imu_model_, camera_error_})
    connect(b, QOverload<int>::of(&QComboBox::currentIndexChanged), this, [this] {
      if (!refreshing_) FromWidgets();
    });
  for (QLineEdit* e : {data_, camera_})
    connect(e, &QLineEdit::textChanged, this, [this] {
      if (!refreshing_) FromWidgets();
    });
  connect(effects_, &QListWidget::itemChanged, this, [this] {
    if (!refreshing_) FromWidgets();
  });
  connect(sigma_, QOverload<double>::of(&QDoubleSpinBox::valueChanged), this, [this] {
    if (!refreshing_) FromWidgets();
  });
  connect(save_, &QPushButton::clicked, this, [this] {
    const QString p = QFileDialog::getSaveFileName(this, QStringLiteral("Save profile"), saved_path_,
                                                   QStringLiteral("Profiles (*.yaml)"));
    if (!p.isEmpty()) Save(p);
  });
  connect(use_, &QPushButton::clicked, this, [this] {
    QString p = saved_path_;
    if (p.isEmpty()) p = QFileDialog::getSaveFileName(this, QStringLiteral("Save profile"), {}, QStringLiteral("Profiles (*.yaml)"));
    if (!p.isEmpty() && Save(p)) emit UseForRun(p);
  });
  Refresh();
}

QString ProfilePanel::ValidationText() const { return validation_->text(); }

void ProfilePanel::Refresh() {
  refreshing_ = true;
  data_->setText(QString::fromStdString(editor_.data_path));
  camera_->setText(QString::fromStdString(editor_.camera));
  Select(source_, editor_.data_source);
  Select(imu_model_, editor_.imu_model);
  Select(camera_error_, editor_.camera_error);
  imu_description_->setText(imu_model_->currentData(Qt::ToolTipRole).toString());
  error_description_->setText(camera_error_->currentData(Qt::ToolTipRole).toString());
  effects_->clear();
  for (const EffectInfo& e : editor_.AvailableEffects()) {
    auto* item = new QListWidgetItem(QString::fromStdString(e.name), effects_);
    item->setFlags(item->flags() | Qt::ItemIsUserCheckable);
    const bool on = std::find(editor_.effects.begin(), editor_.effects.end(), e.name) != editor_.effects.end();
    item->setCheckState(on ? Qt::Checked : Qt::Unchecked);
    item->setToolTip(QString::fromStdString("estimates " + e.parameters + "; absent: " + e.neutral +
                                            (e.signature.empty() ? "" : "; unmodelled it leaves: " + e.signature)));
  }
  sigma_->setValue(std::isfinite(editor_.reprojection_sigma_px) ? editor_.reprojection_sigma_px : 0.0);
  refreshing_ = false;
  Validate();
}

void ProfilePanel::FromWidgets() {
  const std::string old_model = editor_.imu_model, old_error = editor_.camera_error;
  editor_.data_path = data_->text().trimmed().toStdString();
  editor_.camera = camera_->text().trimmed().toStdString();
  editor_.data_source = source_->currentText().toStdString();
  editor_.imu_model = imu_model_->currentText().toStdString();
  editor_.camera_error = camera_error_->currentText().toStdString();
  editor_.effects.clear();
  for (int i = 0; i < effects_->count(); ++i)
    if (effects_->item(i)->checkState() == Qt::Checked) editor_.effects.push_back(effects_->item(i)->text().toStdString());
  editor_.reprojection_sigma_px = sigma_->value() > 0 ? sigma_->value() : NAN;
  if (editor_.imu_model != old_model || editor_.camera_error != old_error) {
    // Other effects on offer: keep the checked ones the new choice has.
    std::vector<std::string> kept;
    for (const EffectInfo& e : editor_.AvailableEffects())
      if (std::find(editor_.effects.begin(), editor_.effects.end(), e.name) != editor_.effects.end()) kept.push_back(e.name);
    editor_.effects = kept;
    Refresh();
    return;
  }
  Validate();
}

void ProfilePanel::Validate() {
  const std::string problem = editor_.Validate();
  valid_ = problem.empty();
  validation_->setStyleSheet(valid_ ? QStringLiteral("color: #006000") : QStringLiteral("color: #b00000"));
  validation_->setText(valid_ ? QStringLiteral("valid (vical profile check accepts it)") : QString::fromStdString(problem));
  yaml_->setPlainText(QString::fromStdString(editor_.Yaml()));
  effective_->setPlainText(valid_ ? QString::fromStdString(editor_.EffectiveYaml()) : QString());
  save_->setEnabled(valid_);
  use_->setEnabled(valid_);
}

bool ProfilePanel::Load(const QString& path) {
  try {
    editor_.Load(path.toStdString());
    saved_path_ = path;
    Refresh();
    return true;
  } catch (const Error& e) {
    validation_->setStyleSheet(QStringLiteral("color: #b00000"));
    validation_->setText(QString::fromStdString(e.what()));
    valid_ = false;
    return false;
  }
}

bool ProfilePanel::Save(const QString& path) {
  try {
    editor_.Save(path.toStdString());
    saved_path_ = path;
    validation_->setText(QStringLiteral("saved to ") + path);
    return true;
  } catch (const Error& e) {
    validation_->setStyleSheet(QStringLiteral("color: #b00000"));
    validation_->setText(QString::fromStdString(e.what()));
    return false;
  }
}

}  // namespace vical::ui
