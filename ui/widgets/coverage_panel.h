#pragma once
// The coverage panel: a `vical detect` output folder — one row per camera (frames, corners,
// regions covered, border shares, hints), the selected camera's heat map of where its corners fell
// and its distance and view-angle histograms, the overlay images the run drew (a slider through
// them), and the coverage text with its hints.
#include <QImage>
#include <QWidget>
#include <memory>
#include <vector>

#include "ui/models/coverage_model.h"

class QLabel;
class QPlainTextEdit;
class QSlider;
class QTableView;
class QVBoxLayout;

namespace vical::ui {

class PlotWidget;

// An image drawn to fit the widget, keeping its aspect ratio (the overlays).
class ImageView : public QWidget {
  Q_OBJECT
 public:
  explicit ImageView(QWidget* parent = nullptr);
  void SetImage(QImage image, QString text);  // text: shown where there is no image
  bool HasImage() const { return !image_.isNull(); }
  QSize sizeHint() const override { return {560, 360}; }

 protected:
  void paintEvent(QPaintEvent* event) override;

 private:
  QImage image_;
  QString text_;
};

class CoveragePanel : public QWidget {
  Q_OBJECT
 public:
  explicit CoveragePanel(QWidget* parent = nullptr);
  void SetCoverage(std::unique_ptr<CoverageData> data);
  const CoverageData* Data() const { return data_.get(); }
  CoverageTableModel* Cameras() { return &cameras_; }
  void SelectCamera(int index);
  int SelectedCamera() const { return camera_; }
  const std::vector<PlotWidget*>& Plots() const { return plots_; }
  // The overlay shown (its path; empty where the camera has none) and how many there are.
  QString OverlayPath() const { return overlay_path_; }
  int OverlayCount() const;
  void ShowOverlay(int index);

 private:
  std::unique_ptr<CoverageData> data_;
  CoverageTableModel cameras_;
  int camera_ = -1;
  QLabel* title_;
  QTableView* table_;
  QVBoxLayout* plot_layout_;
  std::vector<PlotWidget*> plots_;
  QSlider* overlay_slider_;
  QLabel* overlay_label_;
  ImageView* overlay_image_;
  QString overlay_path_;
  QPlainTextEdit* summary_;
};

}  // namespace vical::ui
