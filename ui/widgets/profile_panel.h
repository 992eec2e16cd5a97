#pragma once
// The profile editor panel: the plugins of each kind from the registry (descriptions as tooltips
// and beside the choice), the effects the chosen model and camera error can estimate, the values
// checked on every change by `vical profile check`'s code (the message names the key), the
// effective values with every default, and Save / Use for the run.
#include <QWidget>
#include <memory>

#include "ui/models/profile_editor.h"

class QCheckBox;
class QComboBox;
class QDoubleSpinBox;
class QLabel;
class QLineEdit;
class QListWidget;
class QPlainTextEdit;
class QPushButton;

namespace vical::ui {

class ProfilePanel : public QWidget {
  Q_OBJECT
 public:
  explicit ProfilePanel(PluginRegistry* registry, QWidget* parent = nullptr);
  ProfileEditor& Editor() { return editor_; }
  // Shows the editor's choices in the widgets (after Load or a change made in code).
  void Refresh();
  // Opens a profile file; false with the message in ValidationText where it does not load.
  bool Load(const QString& path);
  bool Save(const QString& path);
  QString ValidationText() const;
  bool Valid() const { return valid_; }
  QComboBox* ImuModelBox() { return imu_model_; }
  QListWidget* EffectList() { return effects_; }

 signals:
  void UseForRun(QString profile_path);

 private:
  void FromWidgets();
  void Validate();

  ProfileEditor editor_;
  bool valid_ = false, refreshing_ = false;
  QLineEdit *data_, *camera_;
  QComboBox *source_, *imu_model_, *camera_error_;
  QLabel *imu_description_, *error_description_, *validation_;
  QListWidget* effects_;
  QDoubleSpinBox* sigma_;
  QPlainTextEdit *yaml_, *effective_;
  QPushButton *save_, *use_;
  QString saved_path_;
};

}  // namespace vical::ui
