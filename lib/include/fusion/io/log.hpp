#pragma once
// A log directory (contract: ../shared/contracts/log-format.md): rig.yaml, one folder per
// stream named as its sensor, optional target.yaml and map/.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "fusion/io/rig.hpp"
#include "fusion/io/streams.hpp"

namespace fusion::io {

struct LogDir {
  std::filesystem::path root;
  Rig rig;

  /// Opens a log: checks the folder exists and reads its rig (or `rig_override` when given).
  /// Errors (kInvalidInput) name the missing folder or file.
  static LogDir Open(const std::filesystem::path& root,
                     const std::optional<std::filesystem::path>& rig_override = std::nullopt);

  std::filesystem::path StreamDir(const std::string& stream) const { return root / stream; }
  /// The stream folder exists and has a data.csv.
  bool HasStream(const std::string& stream) const;
  /// Sensors of the rig of a type whose stream is present, sorted by name.
  std::vector<std::string> Streams(StreamType type) const;
  /// `map/map.yaml` when present.
  std::optional<std::filesystem::path> MapYaml() const;
  /// Checks that the first frame of an image stream has the resolution the rig gives the sensor
  /// (from the PNG's header, nothing decoded), so that no per-pixel table is built for a size the
  /// images do not have. InputError naming the frame and the rig's resolution; nothing when the
  /// stream has no frames or the first does not read as a PNG (its decoder says why later).
  /// `frames`: the stream's records, as the caller read them (ReadImageStream).
  void CheckFirstFrameResolution(const std::string& stream, const std::vector<ImageRecord>& frames) const;
  /// Absolute path of an image record's payload.
  std::filesystem::path ImagePath(const std::string& stream, const std::string& filename) const {
    return root / stream / "data" / filename;
  }
};

}  // namespace fusion::io
