#include "ui/widgets/plot_widget.h"

#include <QPainter>
#include <QPainterPath>
#include <algorithm>
#include <cmath>
#include <set>

namespace vical::ui {

PlotWidget::PlotWidget(QWidget* parent) : QWidget(parent) {
  setAutoFillBackground(true);
  QPalette p = palette();
  p.setColor(QPalette::Window, Qt::white);
  setPalette(p);
}

void PlotWidget::SetPlot(std::optional<Plot> plot) {
  plot_ = std::move(plot);
  setToolTip(plot_ ? QString::fromStdString(plot_->caption) : QString());
  update();
}

namespace {

// About `n` round tick values covering [lo, hi].
std::vector<double> Ticks(double lo, double hi, int n) {
  std::vector<double> out;
  if (!(hi > lo)) return out;
  const double raw = (hi - lo) / n, mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double r = raw / mag, step = (r < 1.5 ? 1 : r < 3 ? 2 : r < 7 ? 5 : 10) * mag;
  for (double t = std::ceil(lo / step) * step; t <= hi + 1e-9 * step; t += step) out.push_back(std::abs(t) < 1e-12 * step ? 0 : t);
  return out;
}

QColor Colour(const std::string& c) {
  const QColor q(QString::fromStdString(c));
  return q.isValid() ? q : QColor(Qt::black);
}

struct Axis {
  double lo = 0, hi = 1;
  bool log = false;
  double T(double v) const { return log ? std::log10(v) : v; }
  bool Ok(double v) const { return std::isfinite(v) && (!log || v > 0); }
};

}  // namespace

void PlotWidget::paintEvent(QPaintEvent*) {
  QPainter p(this);
  p.setRenderHint(QPainter::Antialiasing);
  const QRect all = rect();
  p.fillRect(all, Qt::white);
  if (!plot_) {
    p.setPen(Qt::gray);
    p.drawRect(all.adjusted(0, 0, -1, -1));
    p.drawText(all, Qt::AlignCenter, QStringLiteral("no data"));
    return;
  }
  const Plot& plot = *plot_;
  const QFontMetrics fm(font());
  const int caption_h = plot.caption.empty() ? 0 : 2 * fm.height();
  const QRect area = all.adjusted(64, fm.height() + 10, -12, -(2 * fm.height() + 12 + caption_h));
  // Ranges over every finite point (and the bands' upper edges).
  Axis ax{0, 1, plot.options.log_x}, ay{0, 1, plot.options.log_y};
  double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
  for (const PlotSeries& s : plot.series) {
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!ax.Ok(s.x[i])) continue;
      const double xt = ax.T(s.x[i]);
      x0 = std::min(x0, xt), x1 = std::max(x1, xt);
      for (double y : {s.y[i], i < s.y_hi.size() ? s.y_hi[i] : NAN})
        if (ay.Ok(y)) y0 = std::min(y0, ay.T(y)), y1 = std::max(y1, ay.T(y));
    }
  }
  if (plot.heatmap) {
    x0 = std::min(x0, plot.heatmap->x0), x1 = std::max(x1, plot.heatmap->x1);
    y0 = std::min({y0, plot.heatmap->y0, plot.heatmap->y1}), y1 = std::max({y1, plot.heatmap->y0, plot.heatmap->y1});
  }
  if (!std::isfinite(x0)) x0 = 0, x1 = 1;
  if (!std::isfinite(y0)) y0 = 0, y1 = 1;
  if (plot.options.symmetric_y) y1 = std::max(std::abs(y0), std::abs(y1)), y0 = -y1;
  if (x1 <= x0) x1 = x0 + 1;
  if (y1 <= y0) y0 -= 0.5, y1 += 0.5;
  const double pad = 0.04 * (y1 - y0);
  y0 -= pad, y1 += pad;
  ax.lo = x0, ax.hi = x1, ay.lo = y0, ay.hi = y1;
  auto px = [&](double x) { return area.left() + (ax.T(x) - ax.lo) / (ax.hi - ax.lo) * area.width(); };
  auto py = [&](double y) { return area.bottom() - (ay.T(y) - ay.lo) / (ay.hi - ay.lo) * area.height(); };

  // Title, frame, grid and ticks.
  p.setPen(Qt::black);
  QFont bold = font();
  bold.setBold(true);
  p.setFont(bold);
  p.drawText(QRect(all.left(), 2, all.width(), fm.height() + 4), Qt::AlignHCenter | Qt::AlignVCenter,
             QString::fromStdString(plot.options.title.empty() ? plot.name : plot.options.title));
  p.setFont(font());
  p.setPen(QPen(QColor(230, 230, 230), 1));
  const auto xt = Ticks(ax.lo, ax.hi, 6), yt = Ticks(ay.lo, ay.hi, 5);
  for (double t : xt) p.drawLine(QPointF(area.left() + (t - ax.lo) / (ax.hi - ax.lo) * area.width(), area.top()),
                                 QPointF(area.left() + (t - ax.lo) / (ax.hi - ax.lo) * area.width(), area.bottom()));
  for (double t : yt) p.drawLine(QPointF(area.left(), area.bottom() - (t - ay.lo) / (ay.hi - ay.lo) * area.height()),
                                 QPointF(area.right(), area.bottom() - (t - ay.lo) / (ay.hi - ay.lo) * area.height()));
  p.setPen(Qt::black);
  for (double t : xt) {
    const double x = area.left() + (t - ax.lo) / (ax.hi - ax.lo) * area.width();
    const QString label = ax.log ? QStringLiteral("1e%1").arg(t) : QString::number(t, 'g', 4);
    p.drawText(QRectF(x - 40, area.bottom() + 2, 80, fm.height()), Qt::AlignHCenter, label);
  }
  for (double t : yt) {
    const double y = area.bottom() - (t - ay.lo) / (ay.hi - ay.lo) * area.height();
    const QString label = ay.log ? QStringLiteral("1e%1").arg(t) : QString::number(t, 'g', 4);
    p.drawText(QRectF(0, y - fm.height() / 2.0, area.left() - 4, fm.height()), Qt::AlignRight | Qt::AlignVCenter, label);
  }
  p.drawText(QRect(area.left(), area.bottom() + fm.height() + 2, area.width(), fm.height() + 2), Qt::AlignHCenter,
             QString::fromStdString(plot.options.x_label));
  p.save();
  p.translate(10, area.center().y());
  p.rotate(-90);
  p.drawText(QRect(-area.height() / 2, -fm.height() + 4, area.height(), fm.height() + 4), Qt::AlignHCenter,
             QString::fromStdString(plot.options.y_label));
  p.restore();

  p.setClipRect(area);
  if (plot.heatmap && plot.heatmap->cols > 0 && plot.heatmap->rows > 0) {
    const Heatmap& h = *plot.heatmap;
    double vmax = h.colour_max;
    if (!std::isfinite(vmax)) {
      vmax = 0;
      for (double v : h.values)
        if (std::isfinite(v)) vmax = std::max(vmax, v);
    }
    const double cw = (h.x1 - h.x0) / h.cols, ch = (h.y1 - h.y0) / h.rows;
    for (int r = 0; r < h.rows; ++r)
      for (int c = 0; c < h.cols; ++c) {
        const double v = h.values[static_cast<size_t>(r) * h.cols + c];
        const QRectF cell(QPointF(px(h.x0 + c * cw), py(h.y0 + r * ch)), QPointF(px(h.x0 + (c + 1) * cw), py(h.y0 + (r + 1) * ch)));
        const double f = vmax > 0 && std::isfinite(v) ? std::clamp(v / vmax, 0.0, 1.0) : 0;
        p.fillRect(cell.normalized(), std::isfinite(v) ? QColor::fromHsvF(0.66 * (1 - f), 0.8, 0.95) : QColor(200, 200, 200));
      }
  }
  for (const PlotSeries& s : plot.series) {
    QColor colour = Colour(s.color);
    const size_t n = std::min(s.x.size(), s.y.size());
    if (s.style == SeriesStyle::kBand) {
      QPainterPath band;
      std::vector<QPointF> lo, hi;
      for (size_t i = 0; i < n && i < s.y_hi.size(); ++i)
        if (ax.Ok(s.x[i]) && ay.Ok(s.y[i]) && ay.Ok(s.y_hi[i])) lo.push_back({px(s.x[i]), py(s.y[i])}), hi.push_back({px(s.x[i]), py(s.y_hi[i])});
      if (lo.empty()) continue;
      band.moveTo(lo.front());
      for (const auto& q : lo) band.lineTo(q);
      for (auto it = hi.rbegin(); it != hi.rend(); ++it) band.lineTo(*it);
      band.closeSubpath();
      colour.setAlphaF(0.18);
      p.fillPath(band, colour);
      continue;
    }
    QPen pen(colour, 1.3);
    if (s.dashed) pen.setStyle(Qt::DashLine);
    p.setPen(pen);
    if (s.style == SeriesStyle::kPoints) {
      p.setBrush(colour);
      for (size_t i = 0; i < n; ++i)
        if (ax.Ok(s.x[i]) && ay.Ok(s.y[i])) p.drawEllipse(QPointF(px(s.x[i]), py(s.y[i])), 1.6, 1.6);
      p.setBrush(Qt::NoBrush);
      continue;
    }
    QPainterPath path;
    bool open = false;
    for (size_t i = 0; i < n; ++i) {
      if (!ax.Ok(s.x[i]) || !ay.Ok(s.y[i])) {
        open = false;  // a gap
        continue;
      }
      const QPointF q(px(s.x[i]), py(s.y[i]));
      if (!open) path.moveTo(q), open = true;
      else if (s.style == SeriesStyle::kSteps) path.lineTo(QPointF(q.x(), path.currentPosition().y())), path.lineTo(q);
      else path.lineTo(q);
    }
    p.drawPath(path);
  }
  p.setClipping(false);
  p.setPen(Qt::black);
  p.drawRect(area);

  // Legend: each distinct label once, top right inside the frame.
  std::vector<std::pair<QString, const PlotSeries*>> legend;
  std::set<std::string> seen;
  for (const PlotSeries& s : plot.series)
    if (!s.label.empty() && seen.insert(s.label).second) legend.push_back({QString::fromStdString(s.label), &s});
  int w = 0;
  for (const auto& [label, s] : legend) w = std::max(w, fm.horizontalAdvance(label));
  if (!legend.empty()) {
    const int lh = fm.height(), lw = w + 34;
    QRect box(area.right() - lw - 6, area.top() + 6, lw, lh * static_cast<int>(legend.size()) + 6);
    p.fillRect(box, QColor(255, 255, 255, 220));
    p.setPen(QColor(160, 160, 160));
    p.drawRect(box);
    for (size_t i = 0; i < legend.size(); ++i) {
      const PlotSeries& s = *legend[i].second;
      const int y = box.top() + 3 + static_cast<int>(i) * lh + lh / 2;
      QColor c = Colour(s.color);
      if (s.style == SeriesStyle::kBand) {
        c.setAlphaF(0.3);
        p.fillRect(QRect(box.left() + 6, y - 4, 20, 8), c);
      } else {
        QPen pen(c, 2);
        if (s.dashed) pen.setStyle(Qt::DashLine);
        p.setPen(pen);
        p.drawLine(box.left() + 6, y, box.left() + 26, y);
      }
      p.setPen(Qt::black);
      p.drawText(QRect(box.left() + 30, y - lh / 2, w + 4, lh), Qt::AlignVCenter, legend[i].first);
    }
  }
  if (caption_h > 0) {
    p.setPen(QColor(80, 80, 80));
    p.drawText(QRect(all.left() + 6, all.bottom() - caption_h, all.width() - 12, caption_h), static_cast<int>(Qt::TextWordWrap) | static_cast<int>(Qt::AlignLeft),
               QString::fromStdString(plot.caption));
  }
}

}  // namespace vical::ui
