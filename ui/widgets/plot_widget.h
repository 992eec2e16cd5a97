#pragma once
// Draws one vical::Plot (core/io/svg_plot.h: the same plot data the HTML report draws as SVG) with
// QPainter: its curves, bands, points and heat map, axes with ticks, title, legend; the plot's
// caption (what its bands and colours mean) is the tooltip and is printed under it.
#include <QWidget>
#include <optional>

#include "core/io/svg_plot.h"

namespace vical::ui {

class PlotWidget : public QWidget {
  Q_OBJECT
 public:
  explicit PlotWidget(QWidget* parent = nullptr);
  void SetPlot(std::optional<Plot> plot);  // nullopt: an empty frame saying "no data"
  const std::optional<Plot>& CurrentPlot() const { return plot_; }
  QSize sizeHint() const override { return {640, 300}; }
  QSize minimumSizeHint() const override { return {320, 200}; }

 protected:
  void paintEvent(QPaintEvent* event) override;

 private:
  std::optional<Plot> plot_;
};

}  // namespace vical::ui
