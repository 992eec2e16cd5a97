#pragma once
// The 3D view (VTK): the target, the IMU trajectory coloured by time or by the frame's
// reprojection error, the IMU and camera frames, the accelerometer axis positions of a size-effect
// fit with their sigma ellipsoids, and a ghost camera frame per compared fit. Orbit (left drag),
// pan (middle or shift-left), zoom (wheel or right drag), Reset view.
#include <QWidget>
#include <memory>

#include "ui/models/scene_model.h"

class QComboBox;
class QLabel;
class QVBoxLayout;
class QVTKOpenGLNativeWidget;

namespace vical::ui {

class ScenePanel : public QWidget {
  Q_OBJECT
 public:
  explicit ScenePanel(QWidget* parent = nullptr);
  ~ScenePanel() override;
  // What to draw: the scene of a comparison on a fit's frames (kept for re-colouring).
  void SetSource(std::shared_ptr<const ComparisonData> comparison, std::shared_ptr<const FramesData> frames,
                 const PluginRegistry* registry);
  const Scene& CurrentScene() const { return scene_; }
  bool HasScene() const { return comparison_ && frames_; }
  void SetColouring(TrajectoryColour colour);
  void ResetView();
  // Turns the camera about the view's up axis (the scripted mode's --camera-azimuth).
  void Azimuth(double degrees);
  int ActorCount() const;

 protected:
  // The OpenGL view is made when the panel is first shown: a window whose 3D tab is never opened
  // needs no GL context (the offscreen platform has none).
  void showEvent(QShowEvent* event) override;

 private:
  void Rebuild();
  void Render();

  std::shared_ptr<const ComparisonData> comparison_;
  std::shared_ptr<const FramesData> frames_;
  const PluginRegistry* registry_ = nullptr;
  SceneOptions options_;
  Scene scene_;
  QVTKOpenGLNativeWidget* view_ = nullptr;
  QVBoxLayout* layout_;
  QComboBox* colouring_;
  QLabel* caption_;
  struct Vtk;
  std::unique_ptr<Vtk> vtk_;
};

}  // namespace vical::ui
