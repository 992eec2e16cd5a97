#pragma once
// Number formatting shared by the workbench's tables: what a cell's text shows of its number.
#include <QString>
#include <QVariant>
#include <cmath>

namespace vical::ui {

// `v` with `digits` significant digits; "-" for NaN (no value).
inline QString Number(double v, int digits = 6) {
  if (!std::isfinite(v)) return QStringLiteral("-");
  return QString::number(v, 'g', digits);
}

// "v +- s" with the value to the sigma's precision (two significant digits of the sigma).
inline QString ValueSigma(double v, double s) {
  if (!std::isfinite(s) || s <= 0) return Number(v);
  const int decimals = std::max(0, 1 - static_cast<int>(std::floor(std::log10(s))));
  if (decimals > 8 || std::abs(v) >= 1e6) return Number(v) + QString::fromUtf8(" \u00b1 ") + Number(s, 2);
  return QString::number(v, 'f', decimals) + QString::fromUtf8(" \u00b1 ") + QString::number(s, 'f', decimals);
}

// A table's column headers: the name (DisplayRole) and what it means (ToolTipRole) of column
// `section`, from parallel arrays of `count` entries each.
struct ColumnHeader {
  const char* name;
  const char* tip;
};
template <size_t N>
QVariant HeaderOf(const ColumnHeader (&columns)[N], int section, Qt::Orientation orientation, int role) {
  if (orientation != Qt::Horizontal || section < 0 || section >= static_cast<int>(N)) return {};
  if (role == Qt::DisplayRole) return QString::fromUtf8(columns[section].name);
  if (role == Qt::ToolTipRole) return QString::fromUtf8(columns[section].tip);
  return {};
}

}  // namespace vical::ui
