#pragma once
// calibration.yaml of the log contract (written by fusion-calibrate; rendered calibration sets
// keep their ground truth in the same shape): every camera's T_ref_cam and camera pairs.
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "fusion/core/types.hpp"

namespace fusion::io {

struct CalibrationPair {
  std::string from, to;
  Isometry3 T_to_from = Isometry3::Identity();  ///< p_to = T_to_from * p_from
};

struct CalibrationFile {
  std::string reference;
  std::map<std::string, Isometry3> T_ref_cam;  ///< by camera name
  std::vector<CalibrationPair> pairs;
};

/// Reads the contract's keys (reference, cameras.<name>.T_ref_cam, pairs[].from/to/T_to_from);
/// other keys (rms_px, views, uncertainties...) are extensions and are not interpreted here.
/// Errors (kInvalidInput) name the file and key.
CalibrationFile ReadCalibrationFile(const std::filesystem::path& path);

}  // namespace fusion::io
