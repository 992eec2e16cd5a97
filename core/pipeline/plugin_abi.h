#pragma once
// The out-of-tree plugin ABI. A plugin is a shared library exporting
//
//   extern "C" int vical_plugin_register(vical::PluginRegistry* registry, int api_version);
//
// which returns 0 after registering its plugins, or a non-zero value if it was built for another
// API version (it must then register nothing). vical passes kPluginApiVersion. The library must be
// built against the same vical headers and compiler ABI (the registry passes C++ objects).
#include <string>
#include <vector>

#include "core/pipeline/registry.h"

namespace vical {

// 2: camera models project with given intrinsics; camera errors have effects. 3: calibration
// variables carry their unit (Variable::unit). 4: commands and detection outputs register like the
// other kinds (PluginRegistry::AddCommand, AddDetectionOutput); the registry's layout changed, so a
// plugin built for 3 is refused even if it registers neither. 5: a Dataset carries the screening's
// exclusions and the load notes, ImuNoise the measurement ranges, Variable a `held` flag (layouts
// a data source or model plugin sees changed). 6: sensor plugins (PluginRegistry::AddSensor,
// core/estimator/sensor_model.h); a Dataset carries sensor streams, the registry's layout changed.
// 7: sensor plugins decode bag topics (SensorModel::RosMessageTypes, DecodeRosMessage); a target
// gives its pattern as dark rectangles (Target::DarkRegions, for the direct camera error); a
// CameraFrame carries the pixels a data source keeps (DataSourceRequest::pixel_capture).
// 8: CameraError says its factor kind, whether it needs pixels and which error it starts from, and
// is prepared from that start (factor_kind, uses_pixels, starts_from, Prepare); CameraErrorOptions
// carries the direct error's settings; FramePixel levels are on the 8-bit scale; the registry holds
// image renderers for the simulator (AddImageRenderer, PluginKind::kImageRenderer).
// 9: CameraError says which effects a score test cannot see (NotScoreTestable) and shows findings
// of its fit (Findings: figures, outlying pixels); a Variable may be reported transformed
// (reported_as); DetectionStats counts saturated pixels; DirectErrorOptions::max_view_angle_deg.
// 10: DirectErrorOptions::psf_signed and response_gamma (a signed kernel, a gamma response).
//
// The policy: the version goes up by one with every change of a type or function a plugin can see
// (registry, plugin interfaces, the data and graph types they take), and vical loads only plugins
// built for its own version; a plugin is rebuilt against the new headers, most often unchanged.
constexpr int kPluginApiVersion = 10;
constexpr const char* kPluginEntryPoint = "vical_plugin_register";
using PluginEntryPoint = int (*)(PluginRegistry*, int);

// Loads one plugin library; throws vical::Error naming the file on failure (not found, missing
// entry point, version mismatch).
void LoadPluginLibrary(const std::string& path, PluginRegistry* registry);

// Loads every lib*.so in each directory of a ':'-separated plugin path; returns the files loaded.
std::vector<std::string> LoadPluginPath(const std::string& plugin_path, PluginRegistry* registry);

}  // namespace vical
