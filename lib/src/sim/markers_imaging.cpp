// What real cameras do to a calibration set (sim/markers.hpp: ImagingOptions): validation, the
// presets and the YAML form, one field list for reading and writing.
#include <cmath>
#include <iomanip>
#include <sstream>

#include "fusion/core/error.hpp"
#include "fusion/io/yaml.hpp"
#include "fusion/sim/markers.hpp"

namespace fusion::sim {
namespace {

// Every field with its key, for the reader and the writer.
template <typename Options, typename F>
void ForEachImagingField(Options& o, F&& f) {
  f("max_defocus_radius_px", o.max_defocus_radius_px);
  f("exposure_s", o.exposure_s);
  f("max_speed_mps", o.max_speed_mps);
  f("max_rate_dps", o.max_rate_dps);
  f("electrons_per_gray", o.electrons_per_gray);
  f("max_analog_gain", o.max_analog_gain);
  f("vignetting", o.vignetting);
  f("jpeg_quality", o.jpeg_quality);
  f("thin_prism", o.thin_prism);
  f("radial_r8", o.radial_r8);
  f("unsync_instants", o.unsync_instants);
  f("unsync_offset_s", o.unsync_offset_s);
}

}  // namespace

void ImagingOptions::Validate() const {
  const auto need = [](bool ok, const char* rule) {
    if (!ok) throw InputError(std::string("imaging: ") + rule);
  };
  need(max_defocus_radius_px >= 0.0 && max_defocus_radius_px < 50.0, "max_defocus_radius_px must be in [0, 50)");
  need(exposure_s >= 0.0 && exposure_s <= 1.0, "exposure_s must be in [0, 1]");
  need(max_speed_mps >= 0.0 && max_speed_mps <= 10.0, "max_speed_mps must be in [0, 10]");
  need(max_rate_dps >= 0.0 && max_rate_dps <= 1000.0, "max_rate_dps must be in [0, 1000]");
  need(electrons_per_gray >= 0.0, "electrons_per_gray must be >= 0");
  need(max_analog_gain >= 1.0 && max_analog_gain <= 64.0, "max_analog_gain must be in [1, 64]");
  need(vignetting >= 0.0 && vignetting <= 0.95, "vignetting must be in [0, 0.95]");
  need(jpeg_quality >= 0 && jpeg_quality <= 100, "jpeg_quality must be in 0..100 (0: no JPEG)");
  need(std::abs(thin_prism) <= 0.05, "|thin_prism| must be <= 0.05");
  need(std::abs(radial_r8) <= 0.05, "|radial_r8| must be <= 0.05");
  need(unsync_instants >= 0, "unsync_instants must be >= 0");
  need(std::abs(unsync_offset_s) <= 1.0, "|unsync_offset_s| must be <= 1");
}

ImagingOptions ImagingOptions::Realistic() {
  ImagingOptions o;
  o.max_defocus_radius_px = 1.2;
  o.exposure_s = 0.015;
  o.max_speed_mps = 0.3;
  o.max_rate_dps = 20.0;
  o.electrons_per_gray = 20.0;
  o.max_analog_gain = 3.0;
  o.vignetting = 0.35;
  o.jpeg_quality = 75;
  o.thin_prism = 4e-4;
  o.radial_r8 = 2e-4;
  o.unsync_instants = 3;
  o.unsync_offset_s = 0.033;
  return o;
}

ImagingOptions ImagingPreset(const std::string& name, const std::string& flag) {
  if (name == "ideal") return {};
  if (name == "realistic") return ImagingOptions::Realistic();
  throw InputError(flag + ": unknown imaging preset '" + name + "' (ideal | realistic)" +
                   io::DidYouMean(name, {"ideal", "realistic"}));
}

ImagingOptions ReadImagingOptions(const std::filesystem::path& path, ImagingOptions base) {
  io::StrictMap m(io::LoadYamlFile(path), path.string());
  ForEachImagingField(base, [&](const char* key, auto& field) { field = m.Get(key, field); });
  m.Finish();
  try {
    base.Validate();
  } catch (const Error& e) {
    throw InputError(path.string() + ": " + e.what());
  }
  return base;
}

std::string ImagingYaml(const ImagingOptions& imaging) {
  std::ostringstream s;
  s << std::setprecision(12);
  ForEachImagingField(imaging, [&](const char* key, const auto& field) { s << key << ": " << field << "\n"; });
  return s.str();
}

}  // namespace fusion::sim
