#include "fusion/io/target.hpp"

#include <cstdio>

#include "fusion/core/error.hpp"
#include "fusion/io/atomic.hpp"
#include "fusion/io/yaml.hpp"

namespace fusion::io {

std::string ToString(TargetType type) {
  switch (type) {
    case TargetType::kArucoMarkers: return "aruco_markers";
    case TargetType::kArucoGrid: return "aruco_grid";
    case TargetType::kCharuco: return "charuco";
    case TargetType::kCheckerboard: return "checkerboard";
    case TargetType::kAprilGrid: return "aprilgrid";
  }
  return "aruco_markers";
}

namespace {
// Printed targets are centimetres to a metre or so; a length above this was written in
// millimetres (or centimetres), the commonest mistake with target files.
constexpr double kMaxTargetLength_m = 2.0;
// A printable target has at most this many squares, markers or corners a side (Kalibr's and
// OpenCV's boards have a few to a few dozen).
constexpr int kMaxTargetSide = 100;

double Positive(StrictMap& y, const std::string& key) {
  const double v = y.Required<double>(key);
  if (!(v > 0)) throw InputError(y.WhereKey(key) + ": must be positive");
  return v;
}
// A length of the target (metres): positive and at most kMaxTargetLength_m.
double Length(StrictMap& y, const std::string& key) {
  const double v = Positive(y, key);
  if (v > kMaxTargetLength_m) {
    char text[200];
    std::snprintf(text, sizeof(text), ": %g m is not a printable target; lengths are metres (%g mm is %g)", v, v,
                  v / 1000.0);
    throw InputError(y.WhereKey(key) + text);
  }
  return v;
}
// A count of squares, markers or corners along a side of the target: at least `min` and at most
// kMaxTargetSide (boards, markers and detections are built for every one of them).
int SideCount(StrictMap& y, const std::string& key, int min = 1) {
  const int v = y.Required<int>(key);
  if (v < min || v > kMaxTargetSide)
    throw InputError(y.WhereKey(key) + ": must be an integer in [" + std::to_string(min) + ", " +
                     std::to_string(kMaxTargetSide) + "]");
  return v;
}
}  // namespace

TargetSpec ParseTarget(const std::string& yaml_text, const std::string& origin) {
  StrictMap y(LoadYamlString(yaml_text, origin), origin);
  TargetSpec t;
  t.origin = origin;
  const auto type = y.Required<std::string>("target_type");
  if (type == "aruco_markers") {
    t.type = TargetType::kArucoMarkers;
    t.dictionary = y.Required<std::string>("dictionary");
    t.marker_length_m = Length(y, "marker_length");
    t.ids = y.Get<std::vector<int>>("ids", {});
  } else if (type == "aruco_grid") {
    t.type = TargetType::kArucoGrid;
    t.dictionary = y.Required<std::string>("dictionary");
    t.rows = SideCount(y, "rows");
    t.cols = SideCount(y, "cols");
    t.marker_length_m = Length(y, "marker_length");
    t.marker_separation_m = Length(y, "marker_separation");
    t.first_id = y.Get<int>("first_id", 0);
  } else if (type == "charuco") {
    t.type = TargetType::kCharuco;
    t.dictionary = y.Required<std::string>("dictionary");
    // OpenCV's CharucoBoard asserts squaresX > 1 && squaresY > 1: rows: 1 was an internal error.
    t.rows = SideCount(y, "rows", 2);
    t.cols = SideCount(y, "cols", 2);
    t.square_length_m = Length(y, "square_length");
    t.marker_length_m = Length(y, "marker_length");
    if (t.marker_length_m >= t.square_length_m)
      throw InputError(y.WhereKey("marker_length") + ": must be smaller than square_length");
    t.first_id = y.Get<int>("first_id", 0);
  } else if (type == "checkerboard") {
    t.type = TargetType::kCheckerboard;
    if (y.Has("targetCols")) {  // Kalibr's checkerboard file
      t.cols = SideCount(y, "targetCols");
      t.rows = SideCount(y, "targetRows");
      t.square_length_m = Length(y, "rowSpacingMeters");
      const double col_spacing = y.Get<double>("colSpacingMeters", t.square_length_m);
      if (std::abs(col_spacing - t.square_length_m) > 1e-9)
        throw InputError(y.WhereKey("colSpacingMeters") + ": only square checkerboards are supported");
    } else {
      t.rows = SideCount(y, "rows");
      t.cols = SideCount(y, "cols");
      t.square_length_m = Length(y, "square_length");
    }
  } else if (type == "aprilgrid") {  // Kalibr's aprilgrid file
    t.type = TargetType::kAprilGrid;
    t.dictionary = "DICT_APRILTAG_36h11";
    t.cols = SideCount(y, "tagCols");
    t.rows = SideCount(y, "tagRows");
    t.marker_length_m = Length(y, "tagSize");
    t.marker_separation_m = t.marker_length_m * Positive(y, "tagSpacing");
    t.first_id = y.Get<int>("codeOffset", 0);
  } else {
    const std::vector<std::string> types = {"aruco_markers", "aruco_grid", "charuco", "checkerboard", "aprilgrid"};
    throw InputError(y.WhereKey("target_type") + ": unknown target type '" + type + "'" + DidYouMean(type, types) +
                     " (" + JoinNames(types) + ")");
  }
  y.Finish();
  return t;
}

TargetSpec ReadTarget(const std::filesystem::path& path) { return ParseTarget(ReadTextFile(path), path.string()); }

}  // namespace fusion::io
