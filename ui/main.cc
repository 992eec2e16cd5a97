// vical-gui: the desktop workbench. Interactive by default; with --screenshot it renders one panel
// of what --open names into a PNG and exits (the documentation's pictures and the screenshot tests).
//
//   vical-gui [--open PATH] [--panel NAME] [--section TITLE] [--screenshot FILE.png] [--size WxH]
//             [--camera-azimuth DEG] [--plugin-path DIRS]
#include <QApplication>
#include <QSurfaceFormat>
#include <QVTKOpenGLNativeWidget.h>
#include <QFile>
#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QListWidget>
#include <QTableView>
#include <QTimer>
#include <cstdio>
#include <cstdlib>

#include "core/pipeline/plugin_abi.h"
#include "core/util/error.h"
#include "plugins/all_plugins.h"
#include "ui/widgets/comparison_panel.h"
#include "ui/widgets/coverage_panel.h"
#include "ui/widgets/discovery_panel.h"
#include "ui/widgets/frames_panel.h"
#include "ui/widgets/ingest_panel.h"
#include "ui/widgets/main_window.h"
#include "ui/widgets/plot_widget.h"
#include "ui/widgets/profile_panel.h"
#include "ui/widgets/scene_panel.h"

namespace {

void Usage() {
  std::fprintf(stderr,
               "usage: vical-gui [--open PATH] [--panel NAME] [--screenshot FILE.png] [--size WxH] [--plugin-path DIRS]\n"
               "  --open PATH        a dataset folder, .bag, .lcmlog, profile .yaml or vical output folder\n"
               "  --panel NAME       the panel to show: %s\n"
               "  --section TITLE    the comparison panel's plot section to show (e.g. \"Sensor mag0 (magnetometer)\")\n"
               "  --screenshot FILE  render the window into FILE (PNG) and exit; FILE.json says what it shows\n"
               "  --size WxH         window size (default 1400x900)\n"
               "  --camera-azimuth D turn the 3D view's camera by D degrees about its up axis\n"
               "  --plugin-path DIRS ':'-separated folders whose lib*.so plugins are loaded (also VICAL_PLUGIN_PATH)\n",
               vical::ui::MainWindow::PanelNames().join(", ").toStdString().c_str());
}

}  // namespace

int main(int argc, char** argv) {
  // The 3D view's OpenGL context (VTK's), set before the application exists.
  QSurfaceFormat::setDefaultFormat(QVTKOpenGLNativeWidget::defaultFormat());
  QApplication app(argc, argv);
  QString open, panel, section, screenshot, plugin_path = qEnvironmentVariable("VICAL_PLUGIN_PATH");
  double azimuth = 0;
  int width = 1400, height = 900;
  const QStringList args = app.arguments();
  for (int i = 1; i < args.size(); ++i) {
    const QString& a = args[i];
    auto value = [&]() -> QString {
      if (i + 1 >= args.size()) {
        std::fprintf(stderr, "vical-gui: %s needs a value\n", a.toStdString().c_str());
        std::exit(2);
      }
      return args[++i];
    };
    if (a == "--open") open = value();
    else if (a == "--panel") panel = value();
    else if (a == "--section") section = value();
    else if (a == "--screenshot") screenshot = value();
    else if (a == "--plugin-path") plugin_path = value();
    else if (a == "--camera-azimuth") {
      bool ok = false;
      azimuth = value().toDouble(&ok);
      if (!ok) {
        std::fprintf(stderr, "vical-gui: --camera-azimuth: expected degrees\n");
        return 2;
      }
    }
    else if (a == "--size") {
      const QStringList wh = value().split('x');
      if (wh.size() != 2 || wh[0].toInt() < 200 || wh[1].toInt() < 200) {
        std::fprintf(stderr, "vical-gui: --size: expected WxH, e.g. 1400x900\n");
        return 2;
      }
      width = wh[0].toInt(), height = wh[1].toInt();
    } else if (a == "--help" || a == "-h") {
      Usage();
      return 0;
    } else {
      std::fprintf(stderr, "vical-gui: unknown option '%s'\n", a.toStdString().c_str());
      Usage();
      return 2;
    }
  }
  vical::PluginRegistry registry;
  vical::RegisterAllPlugins(&registry);
  try {
    if (!plugin_path.isEmpty()) vical::LoadPluginPath(plugin_path.toStdString(), &registry);
  } catch (const vical::Error& e) {
    std::fprintf(stderr, "vical-gui: %s\n", e.what());
    return 1;
  }
  vical::ui::MainWindow window(&registry);
  window.resize(width, height);
  bool opened = true;
  if (!open.isEmpty()) opened = window.Open(open);
  if (!panel.isEmpty() && !window.ShowPanel(panel)) {
    std::fprintf(stderr, "vical-gui: --panel: '%s' is not a panel of this version (known: %s)\n", panel.toStdString().c_str(),
                 vical::ui::MainWindow::PanelNames().join(", ").toStdString().c_str());
    return 2;
  }
  if (!section.isEmpty()) {
    if (!window.Comparison()->Sections().contains(section)) {
      std::fprintf(stderr, "vical-gui: --section: the comparison has no section '%s' (it has: %s)\n",
                   section.toStdString().c_str(), window.Comparison()->Sections().join(", ").toStdString().c_str());
      return 2;
    }
    window.Comparison()->SelectSection(section);
  }
  if (screenshot.isEmpty()) {
    window.show();
    return app.exec();
  }
  // Scripted mode: lay out, render, save, say what was drawn, exit.
  window.show();
  for (int i = 0; i < 5; ++i) app.processEvents();
  if (azimuth != 0) window.Scene3d()->Azimuth(azimuth);
  for (int i = 0; i < 5; ++i) app.processEvents();
  const QPixmap pixmap = window.grab();
  if (!pixmap.save(screenshot, "PNG")) {
    std::fprintf(stderr, "vical-gui: %s: cannot be written\n", screenshot.toStdString().c_str());
    return 1;
  }
  QJsonObject info;
  info["panel"] = panel.isEmpty() ? QStringLiteral("run") : panel;
  info["opened"] = open;
  info["error"] = window.ErrorText();
  info["width"] = pixmap.width();
  info["height"] = pixmap.height();
  if (window.CurrentPanel() == window.Comparison()) {
    info["table_rows"] = window.Comparison()->Fits()->rowCount();
    info["parameter_rows"] = window.Comparison()->Parameters()->rowCount();
    info["plots"] = static_cast<int>(window.Comparison()->Plots().size());
    info["sections"] = QJsonArray::fromStringList(window.Comparison()->Sections());
    QStringList names;
    for (const auto* p : window.Comparison()->Plots()) names << QString::fromStdString(p->CurrentPlot() ? p->CurrentPlot()->name : "");
    info["plot_names"] = QJsonArray::fromStringList(names);
  } else if (window.CurrentPanel() == window.Frames()) {
    info["table_rows"] = window.Frames()->Frames()->rowCount();
    info["frame_corners"] = window.Frames()->View()->CornerCount();
    info["frame_has_image"] = window.Frames()->View()->HasImage();
  } else if (window.CurrentPanel() == window.Ingest()) {
    info["available"] = window.Ingest()->Available();
    info["table_rows"] = window.Ingest()->Channels()->rowCount();
  } else if (window.CurrentPanel() == window.ProfileEditorPanel()) {
    info["valid"] = window.ProfileEditorPanel()->Valid();
    info["validation"] = window.ProfileEditorPanel()->ValidationText();
    info["effects_offered"] = window.ProfileEditorPanel()->EffectList()->count();
  } else if (window.CurrentPanel() == window.Scene3d()) {
    info["actors"] = window.Scene3d()->ActorCount();
    info["target_points"] = static_cast<int>(window.Scene3d()->CurrentScene().target_points.size());
    info["trajectory_points"] = static_cast<int>(window.Scene3d()->CurrentScene().trajectory.size());
    info["frames"] = static_cast<int>(window.Scene3d()->CurrentScene().frames.size());
    info["axes"] = static_cast<int>(window.Scene3d()->CurrentScene().axes.size());
  } else if (window.CurrentPanel() == window.Coverage()) {
    info["table_rows"] = window.Coverage()->Cameras()->rowCount();
    info["plots"] = static_cast<int>(window.Coverage()->Plots().size());
    info["overlays"] = window.Coverage()->OverlayCount();
  } else if (window.CurrentPanel() == window.Discovery()) {
    info["table_rows"] = window.Discovery()->Steps()->rowCount();
    info["candidate_rows"] = window.Discovery()->Candidates()->rowCount();
    info["plots"] = static_cast<int>(window.Discovery()->Before().size() + window.Discovery()->After().size());
  }
  QFile f(screenshot + ".json");
  if (f.open(QIODevice::WriteOnly)) f.write(QJsonDocument(info).toJson());
  std::printf("%s written (%dx%d, panel %s)\n", screenshot.toStdString().c_str(), pixmap.width(), pixmap.height(),
              info["panel"].toString().toStdString().c_str());
  if (!opened) {
    std::fprintf(stderr, "vical-gui: %s\n", window.ErrorText().toStdString().c_str());
    return 1;
  }
  return 0;
}
