#include "ui/widgets/scene_panel.h"

#include <QComboBox>
#include <QHBoxLayout>
#include <QLabel>
#include <QPushButton>
#include <QVBoxLayout>
#include <QVTKOpenGLNativeWidget.h>
#include <vtkActor.h>
#include <vtkActor2DCollection.h>
#include <vtkActorCollection.h>
#include <vtkAxesActor.h>
#include <vtkBillboardTextActor3D.h>
#include <vtkCamera.h>
#include <vtkCaptionActor2D.h>
#include <vtkCellArray.h>
#include <vtkDoubleArray.h>
#include <vtkGenericOpenGLRenderWindow.h>
#include <vtkInteractorStyleTrackballCamera.h>
#include <vtkLookupTable.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkPolyData.h>
#include <vtkPolyDataMapper.h>
#include <vtkProperty.h>
#include <vtkRenderWindowInteractor.h>
#include <vtkRenderer.h>
#include <vtkScalarBarActor.h>
#include <vtkSmartPointer.h>
#include <vtkSphereSource.h>
#include <vtkTextProperty.h>
#include <vtkTransform.h>
#include <vtkTransformPolyDataFilter.h>
#include <cmath>

namespace vical::ui {

struct ScenePanel::Vtk {
  vtkSmartPointer<vtkGenericOpenGLRenderWindow> window = vtkSmartPointer<vtkGenericOpenGLRenderWindow>::New();
  vtkSmartPointer<vtkRenderer> renderer = vtkSmartPointer<vtkRenderer>::New();
};

namespace {

void Rgb(const std::string& hex, double* rgb) {
  const QColor c(QString::fromStdString(hex));
  rgb[0] = c.redF(), rgb[1] = c.greenF(), rgb[2] = c.blueF();
}

vtkSmartPointer<vtkMatrix4x4> Matrix(const Pose& T) {
  auto m = vtkSmartPointer<vtkMatrix4x4>::New();
  const Eigen::Matrix4d M = T.Matrix();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m->SetElement(r, c, M(r, c));
  return m;
}

}  // namespace

ScenePanel::ScenePanel(QWidget* parent) : QWidget(parent), vtk_(std::make_unique<Vtk>()) {
  auto* layout = new QVBoxLayout(this);
  layout_ = layout;
  auto* controls = new QHBoxLayout;
  controls->addWidget(new QLabel(QStringLiteral("Trajectory coloured by"), this));
  colouring_ = new QComboBox(this);
  colouring_->addItems({QStringLiteral("time"), QStringLiteral("frame reprojection error")});
  controls->addWidget(colouring_);
  auto* reset = new QPushButton(QStringLiteral("Reset view"), this);
  reset->setToolTip(QStringLiteral("Orbit: left drag; pan: middle drag or shift + left; zoom: wheel or right drag"));
  controls->addWidget(reset);
  controls->addStretch(1);
  layout->addLayout(controls);
  vtk_->window->AddRenderer(vtk_->renderer);
  vtk_->renderer->SetBackground(1, 1, 1);
  caption_ = new QLabel(QStringLiteral("No scene: open a comparison or results folder (its frames.json carries the trajectory)."), this);
  caption_->setWordWrap(true);
  layout->addWidget(caption_);
  connect(colouring_, QOverload<int>::of(&QComboBox::currentIndexChanged), this,
          [this](int i) { SetColouring(i == 0 ? TrajectoryColour::kTime : TrajectoryColour::kResidual); });
  connect(reset, &QPushButton::clicked, this, [this] { ResetView(); });
}

ScenePanel::~ScenePanel() = default;

void ScenePanel::showEvent(QShowEvent* event) {
  if (!view_) {
    view_ = new QVTKOpenGLNativeWidget(this);
    view_->setRenderWindow(vtk_->window);
    vtkNew<vtkInteractorStyleTrackballCamera> style;
    if (vtk_->window->GetInteractor()) vtk_->window->GetInteractor()->SetInteractorStyle(style);
    layout_->insertWidget(1, view_, 1);
  }
  QWidget::showEvent(event);
}

void ScenePanel::Render() {
  if (!view_) return;
  vtk_->window->Render();
  view_->update();
}

void ScenePanel::SetSource(std::shared_ptr<const ComparisonData> comparison, std::shared_ptr<const FramesData> frames,
                           const PluginRegistry* registry) {
  comparison_ = std::move(comparison);
  frames_ = std::move(frames);
  registry_ = registry;
  Rebuild();
  ResetView();
}

void ScenePanel::SetColouring(TrajectoryColour colour) {
  options_.colour = colour;
  colouring_->blockSignals(true);
  colouring_->setCurrentIndex(colour == TrajectoryColour::kTime ? 0 : 1);
  colouring_->blockSignals(false);
  Rebuild();
}

int ScenePanel::ActorCount() const {
  return vtk_->renderer->GetActors()->GetNumberOfItems() + vtk_->renderer->GetActors2D()->GetNumberOfItems();
}

void ScenePanel::ResetView() {
  vtkCamera* camera = vtk_->renderer->GetActiveCamera();
  // From the side the camera saw the target (its -z side; the target's y axis, the images' down
  // direction, down), turned a little so that the depth shows.
  camera->SetFocalPoint(0, 0, 0);
  camera->SetPosition(0, 0, -1);
  camera->SetViewUp(0, -1, 0);
  camera->Azimuth(35);
  camera->Elevation(25);
  camera->OrthogonalizeViewUp();
  vtk_->renderer->ResetCamera();
  vtk_->renderer->ResetCameraClippingRange();
  Render();
}

void ScenePanel::Azimuth(double degrees) {
  vtk_->renderer->GetActiveCamera()->Azimuth(degrees);
  vtk_->renderer->ResetCameraClippingRange();
  Render();
}

void ScenePanel::Rebuild() {
  vtkRenderer* r = vtk_->renderer;
  r->RemoveAllViewProps();
  scene_ = Scene{};
  if (!comparison_ || !frames_ || !registry_) {
    Render();
    return;
  }
  scene_ = BuildScene(*comparison_, *frames_, *registry_, options_);
  caption_->setText(QString::fromStdString(scene_.caption + " " + scene_.target_note));
  // Target points.
  if (!scene_.target_points.empty()) {
    vtkNew<vtkPoints> points;
    vtkNew<vtkCellArray> verts;
    for (const auto& p : scene_.target_points) {
      const vtkIdType id = points->InsertNextPoint(p.x(), p.y(), p.z());
      verts->InsertNextCell(1, &id);
    }
    vtkNew<vtkPolyData> poly;
    poly->SetPoints(points);
    poly->SetVerts(verts);
    vtkNew<vtkPolyDataMapper> mapper;
    mapper->SetInputData(poly);
    vtkNew<vtkActor> actor;
    actor->SetMapper(mapper);
    actor->GetProperty()->SetColor(0.35, 0.35, 0.35);
    actor->GetProperty()->SetPointSize(4);
    r->AddActor(actor);
  }
  // Trajectory, coloured by its scalar (unused frames grey).
  if (scene_.trajectory.size() >= 2) {
    vtkNew<vtkPoints> points;
    vtkNew<vtkDoubleArray> scalars;
    scalars->SetName(scene_.scalar_label.c_str());
    double lo = INFINITY, hi = -INFINITY;
    for (size_t i = 0; i < scene_.trajectory.size(); ++i) {
      const auto& p = scene_.trajectory[i];
      points->InsertNextPoint(p.x(), p.y(), p.z());
      const double v = scene_.trajectory_scalar[i];
      scalars->InsertNextValue(v);
      if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
    }
    vtkNew<vtkCellArray> lines;
    lines->InsertNextCell(static_cast<vtkIdType>(scene_.trajectory.size()));
    for (vtkIdType i = 0; i < static_cast<vtkIdType>(scene_.trajectory.size()); ++i) lines->InsertCellPoint(i);
    vtkNew<vtkPolyData> poly;
    poly->SetPoints(points);
    poly->SetLines(lines);
    poly->GetPointData()->SetScalars(scalars);
    vtkNew<vtkLookupTable> lut;
    lut->SetHueRange(0.66, 0.0);
    lut->SetNanColor(0.7, 0.7, 0.7, 1);
    if (!(hi > lo)) hi = lo + 1;
    lut->SetTableRange(lo, hi);
    lut->Build();
    vtkNew<vtkPolyDataMapper> mapper;
    mapper->SetInputData(poly);
    mapper->SetLookupTable(lut);
    mapper->SetScalarRange(lo, hi);
    mapper->ScalarVisibilityOn();
    vtkNew<vtkActor> actor;
    actor->SetMapper(mapper);
    actor->GetProperty()->SetLineWidth(2);
    r->AddActor(actor);
    vtkNew<vtkScalarBarActor> bar;
    bar->SetLookupTable(lut);
    bar->SetTitle(scene_.scalar_label.c_str());
    bar->SetNumberOfLabels(5);
    bar->SetWidth(0.08);
    bar->SetHeight(0.5);
    bar->GetTitleTextProperty()->SetColor(0, 0, 0);
    bar->GetLabelTextProperty()->SetColor(0, 0, 0);
    r->AddActor2D(bar);
  }
  // Frames: axes and a label each.
  for (const SceneFrame& f : scene_.frames) {
    vtkNew<vtkAxesActor> axes;
    axes->SetTotalLength(f.axis_length, f.axis_length, f.axis_length);
    axes->AxisLabelsOff();
    axes->SetShaftTypeToCylinder();
    axes->SetCylinderRadius(0.03);
    vtkNew<vtkTransform> t;
    t->SetMatrix(Matrix(f.T_target_frame));
    axes->SetUserTransform(t);
    for (vtkProperty* p : {axes->GetXAxisShaftProperty(), axes->GetYAxisShaftProperty(), axes->GetZAxisShaftProperty(),
                           axes->GetXAxisTipProperty(), axes->GetYAxisTipProperty(), axes->GetZAxisTipProperty()})
      p->SetOpacity(f.opacity);
    r->AddActor(axes);
    // Ghosts are named in the caption; the others' labels at their z axis' tip, so that the IMU's and
    // the camera's do not overlap.
    if (f.opacity < 1) continue;
    vtkNew<vtkBillboardTextActor3D> label;
    label->SetInput(f.label.c_str());
    const Eigen::Vector3d tip = f.T_target_frame * Eigen::Vector3d(0, 0, 1.3 * f.axis_length);
    label->SetPosition(tip.x(), tip.y(), tip.z());
    double rgb[3];
    Rgb(f.colour, rgb);
    label->GetTextProperty()->SetColor(rgb);
    label->GetTextProperty()->SetFontSize(14);
    label->GetTextProperty()->SetOpacity(std::max(0.5, f.opacity));
    r->AddActor(label);
  }
  // Accelerometer axis positions: ellipsoids.
  for (const SceneEllipsoid& e : scene_.axes) {
    vtkNew<vtkSphereSource> sphere;
    sphere->SetThetaResolution(24);
    sphere->SetPhiResolution(16);
    sphere->SetRadius(1.0);
    vtkNew<vtkTransform> t;
    Pose at(e.R_target_ellipsoid, e.center_target);
    t->SetMatrix(Matrix(at));
    t->Scale(e.radii.x(), e.radii.y(), e.radii.z());
    vtkNew<vtkTransformPolyDataFilter> placed;
    placed->SetInputConnection(sphere->GetOutputPort());
    placed->SetTransform(t);
    vtkNew<vtkPolyDataMapper> mapper;
    mapper->SetInputConnection(placed->GetOutputPort());
    vtkNew<vtkActor> actor;
    actor->SetMapper(mapper);
    double rgb[3];
    Rgb(e.colour, rgb);
    actor->GetProperty()->SetColor(rgb);
    actor->GetProperty()->SetOpacity(0.6);
    r->AddActor(actor);
  }
  Render();
}

}  // namespace vical::ui
