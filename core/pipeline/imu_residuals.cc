#include "core/pipeline/imu_residuals.h"

#include <cstdio>
#include <fstream>
#include <sstream>

#include "core/util/atomic_file.h"
#include "core/util/error.h"

namespace vical {

void WriteImuResiduals(const std::vector<ImuResidualSeries>& series, const std::string& path) {
  std::ostringstream out;
  out << "#sensor,t [s from the first sample],residual x,residual y,residual z (predicted - measured; rad/s, m/s^2)\n";
  char buf[192];
  for (const auto& s : series) {
    std::snprintf(buf, sizeof buf, "#sigma,%s,%.9g\n", s.sensor.c_str(), s.sigma);
    out << buf;
  }
  for (const auto& s : series)
    for (size_t i = 0; i < s.t_s.size(); ++i) {
      std::snprintf(buf, sizeof buf, "%s,%.9f,%.7g,%.7g,%.7g\n", s.sensor.c_str(), s.t_s[i], s.residual[i].x(),
                    s.residual[i].y(), s.residual[i].z());
      out << buf;
    }
  WriteFileAtomically(path, out.str());
}

std::vector<ImuResidualSeries> ReadImuResiduals(const std::string& path) {
  std::ifstream in(path);
  if (!in) VICAL_THROW(path << ": cannot be opened");
  std::vector<ImuResidualSeries> out;
  auto of = [&](const std::string& sensor) -> ImuResidualSeries& {
    for (auto& s : out)
      if (s.sensor == sensor) return s;
    out.push_back({sensor, 1, {}, {}});
    return out.back();
  };
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty()) continue;
    char sensor[64];
    if (line.rfind("#sigma,", 0) == 0) {
      double sigma = 0;
      if (std::sscanf(line.c_str(), "#sigma,%63[^,],%lf", sensor, &sigma) != 2)
        VICAL_THROW(path << ":" << n << ": expected #sigma,sensor,value");
      of(sensor).sigma = sigma;
      continue;
    }
    if (line[0] == '#') continue;
    double t = 0, x = 0, y = 0, z = 0;
    if (std::sscanf(line.c_str(), "%63[^,],%lf,%lf,%lf,%lf", sensor, &t, &x, &y, &z) != 5)
      VICAL_THROW(path << ":" << n << ": expected sensor,t,rx,ry,rz");
    ImuResidualSeries& s = of(sensor);
    s.t_s.push_back(t);
    s.residual.emplace_back(x, y, z);
  }
  return out;
}

}  // namespace vical
