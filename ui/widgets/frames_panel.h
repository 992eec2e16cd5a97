#pragma once
// The frames panel: the ledger of every frame (used or not and why), a bar chart of the per-frame
// reprojection error, and the selected frame: its image where the dataset has one, the detected
// corners, where the fit puts them and the residual vectors (scaled, the scale shown). Frames can
// be marked by hand or above an error threshold; "Refit" asks for the calibration again without
// them (the workbench runs it and adds it to the comparison as a new row).
#include <QWidget>
#include <memory>

#include "ui/models/frames_model.h"

class QDoubleSpinBox;
class QLabel;
class QPushButton;
class QTableView;

namespace vical::ui {

class PlotWidget;

// One frame drawn: image (or a grey field), detected corners (green), reprojected (red) and the
// residual vectors magnified `scale` times.
class FrameView : public QWidget {
  Q_OBJECT
 public:
  explicit FrameView(QWidget* parent = nullptr);
  void SetFrame(const QImage& image, int width, int height, std::vector<CornerResidual> corners, const QString& title);
  int CornerCount() const { return static_cast<int>(corners_.size()); }
  bool HasImage() const { return !image_.isNull(); }
  double Scale() const { return scale_; }
  QSize sizeHint() const override { return {640, 420}; }

 protected:
  void paintEvent(QPaintEvent* event) override;

 private:
  QImage image_;
  int width_ = 752, height_ = 480;
  std::vector<CornerResidual> corners_;
  QString title_;
  double scale_ = 1;
};

class FramesPanel : public QWidget {
  Q_OBJECT
 public:
  explicit FramesPanel(QWidget* parent = nullptr);
  void SetFrames(std::unique_ptr<FramesData> data);
  const FramesData* Data() const { return data_.get(); }
  FrameTableModel* Frames() { return &frames_; }
  QTableView* FrameTable() { return table_; }
  FrameView* View() { return view_; }
  PlotWidget* Chart() { return chart_; }
  void SelectFrame(int row);
  int SelectedFrame() const { return selected_; }

 signals:
  // The user asked for the calibration without the marked frames: `profile` was written for it.
  void RefitRequested(QString profile, int excluded);

 private:
  void UpdateChart();

  std::unique_ptr<FramesData> data_;
  FrameTableModel frames_;
  QLabel* title_;
  QTableView* table_;
  PlotWidget* chart_;
  FrameView* view_;
  QDoubleSpinBox* threshold_;
  QPushButton *mark_, *clear_, *refit_;
  QLabel* marks_;
  int selected_ = -1;
};

}  // namespace vical::ui
