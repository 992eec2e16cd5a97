#include "core/io/asl_writer.h"

#include <yaml-cpp/yaml.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "core/util/error.h"

namespace vical {
namespace fs = std::filesystem;
namespace {

FILE* Open(const fs::path& p) {
  FILE* f = std::fopen(p.string().c_str(), "w");
  if (!f) VICAL_THROW(p.string() << ": cannot write file");
  return f;
}

}  // namespace

void WriteKalibrTarget(const std::string& path, const KalibrTarget& t) {
  YAML::Emitter out;
  out.SetDoublePrecision(12);
  out << YAML::BeginMap << YAML::Key << "target_type" << YAML::Value << t.target_type;
  for (const auto& [k, v] : t.values) {
    out << YAML::Key << k << YAML::Value;
    if (v == static_cast<int>(v) && (k == "tagRows" || k == "tagCols" || k == "targetRows" || k == "targetCols"))
      out << static_cast<int>(v);
    else
      out << v;
  }
  out << YAML::EndMap;
  std::ofstream f(path);
  if (!f) VICAL_THROW(path << ": cannot write file");
  f << out.c_str() << "\n";
}

void WriteKalibrImuConfig(const std::string& path, const KalibrImu& imu) {
  YAML::Emitter out;
  out.SetDoublePrecision(12);
  out << YAML::BeginMap;
  out << YAML::Key << "rostopic" << YAML::Value << (imu.rostopic.empty() ? "/imu0" : imu.rostopic);
  out << YAML::Key << "update_rate" << YAML::Value << imu.noise.update_rate;
  out << YAML::Key << "accelerometer_noise_density" << YAML::Value << imu.noise.accelerometer_noise_density;
  out << YAML::Key << "accelerometer_random_walk" << YAML::Value << imu.noise.accelerometer_random_walk;
  out << YAML::Key << "gyroscope_noise_density" << YAML::Value << imu.noise.gyroscope_noise_density;
  out << YAML::Key << "gyroscope_random_walk" << YAML::Value << imu.noise.gyroscope_random_walk;
  out << YAML::EndMap;
  std::ofstream f(path);
  if (!f) VICAL_THROW(path << ": cannot write file");
  f << out.c_str() << "\n";
}

void WriteAslDataset(const Dataset& d, const std::vector<KalibrCamera>& cameras, const KalibrImu& imu,
                     const KalibrTarget& target, const std::string& dir) {
  const fs::path root(dir);
  std::error_code ec;
  fs::create_directories(root / "mav0" / "imu0", ec);
  if (ec) VICAL_THROW(dir << ": cannot create folder: " << ec.message());
  WriteKalibrCamchain((root / "camchain.yaml").string(), cameras);
  WriteKalibrImuConfig((root / "imu.yaml").string(), imu);
  WriteKalibrTarget((root / "target.yaml").string(), target);
  FILE* f = Open(root / "mav0" / "imu0" / "data.csv");
  std::fprintf(f, "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
                  "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n");
  for (const auto& s : d.imu.samples)
    std::fprintf(f, "%lld,%.12g,%.12g,%.12g,%.12g,%.12g,%.12g\n", static_cast<long long>(s.t_ns), s.gyro.x(),
                 s.gyro.y(), s.gyro.z(), s.accel.x(), s.accel.y(), s.accel.z());
  std::fclose(f);
  // A rig's further IMUs: mav0/<name>/data.csv and <name>.yaml beside imu.yaml.
  for (const ImuStream& more : d.more_imus) {
    fs::create_directories(root / "mav0" / more.name, ec);
    if (ec) VICAL_THROW(dir << ": cannot create folder: " << ec.message());
    KalibrImu config;
    config.noise = more.noise;
    config.rostopic = "/" + more.name;
    WriteKalibrImuConfig((root / (more.name + ".yaml")).string(), config);
    FILE* m = Open(root / "mav0" / more.name / "data.csv");
    std::fprintf(m, "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
                    "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n");
    for (const auto& s : more.samples)
      std::fprintf(m, "%lld,%.12g,%.12g,%.12g,%.12g,%.12g,%.12g\n", static_cast<long long>(s.t_ns), s.gyro.x(),
                   s.gyro.y(), s.gyro.z(), s.accel.x(), s.accel.y(), s.accel.z());
    std::fclose(m);
  }
  for (const auto& cam : d.cameras) {
    const fs::path cdir = root / "mav0" / cam.name;
    fs::create_directories(cdir, ec);
    if (ec) VICAL_THROW(cdir.string() << ": cannot create folder: " << ec.message());
    FILE* list = Open(cdir / "data.csv");
    FILE* corners = Open(cdir / "corners.csv");
    std::fprintf(list, "#timestamp [ns],filename\n");
    std::fprintf(corners, "#timestamp [ns],point_id,u [px],v [px]\n");
    for (const auto& fr : cam.frames) {
      std::fprintf(list, "%lld,%lld.png\n", static_cast<long long>(fr.t_ns), static_cast<long long>(fr.t_ns));
      for (const auto& c : fr.corners)
        std::fprintf(corners, "%lld,%d,%.10f,%.10f\n", static_cast<long long>(fr.t_ns), c.point_id, c.uv.x(),
                     c.uv.y());
    }
    std::fclose(list);
    std::fclose(corners);
  }
}

}  // namespace vical
