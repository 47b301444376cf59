#include "fusion/io/log.hpp"

#include <system_error>

#include "fusion/core/error.hpp"
#include "fusion/io/atomic.hpp"
#include "fusion/io/images.hpp"
#include "fusion/io/streams.hpp"

namespace fusion::io {
namespace fs = std::filesystem;

LogDir LogDir::Open(const fs::path& root, const std::optional<fs::path>& rig_override) {
  std::error_code ec;
  RequireExists(root, "log directory");
  if (!fs::is_directory(root, ec)) throw InputError(root.string() + ": not a log directory");
  LogDir log;
  log.root = root;
  const fs::path rig_path = rig_override ? *rig_override : root / "rig.yaml";
  RequireExists(rig_path, "rig file");  // a symlink loop was "missing"
  log.rig = ReadRig(rig_path);
  return log;
}

bool LogDir::HasStream(const std::string& stream) const {
  std::error_code ec;
  return fs::is_regular_file(DataCsv(StreamDir(stream)), ec);
}

std::vector<std::string> LogDir::Streams(StreamType type) const {
  std::vector<std::string> out;
  for (const auto& name : rig.SensorsOfType(type))
    if (HasStream(name)) out.push_back(name);
  return out;
}

void LogDir::CheckFirstFrameResolution(const std::string& stream,
                                       const std::vector<ImageRecord>& frames) const {
  const SensorSpec& spec = rig.Sensor(stream);
  if (!spec.camera || frames.empty()) return;
  const fs::path first = ImagePath(stream, frames.front().filename);
  const auto size = PngDimensions(first);
  if (size && (size->first != spec.camera->width || size->second != spec.camera->height))
    throw InputError(first.string() + ": image is " + std::to_string(size->first) + "x" +
                     std::to_string(size->second) + ", the rig says " + std::to_string(spec.camera->width) +
                     "x" + std::to_string(spec.camera->height) + " for sensor " + stream);
}

std::optional<fs::path> LogDir::MapYaml() const {
  std::error_code ec;
  const fs::path p = root / "map" / "map.yaml";
  if (fs::is_regular_file(p, ec)) return p;
  return std::nullopt;
}

}  // namespace fusion::io
