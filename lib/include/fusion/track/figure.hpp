#pragma once
// A figure of tracks (OpenCV adapter of the track module; the algorithm files use no OpenCV):
// the trajectories of the tracks of a `tracks` stream, one colour per id, over the scan points,
// with metric axes (pose frame, metres, +y up), a scale bar and a legend of everything drawn.
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "fusion/core/types.hpp"
#include "fusion/io/streams.hpp"

namespace fusion::track {

struct TrackFigureOptions {
  int plot_side_px = 900;         ///< pixels; the longer side of the plot area (the legend panel and the axes come on top)
  double margin_m = 0.5;          ///< metres of border around the points and trajectories
  bool confirmed_only = true;     ///< draw only the rows of confirmed tracks
  bool moving_only = false;       ///< draw only rows whose moving flag is set
  int max_legend_ids = 30;        ///< ids listed one by one in the legend; more are summarised in one line
  std::string title;              ///< drawn above the plot (optional)
  void Validate() const;          ///< Error (kInvalidInput) naming the broken field
};

/// A BGR image: `points_m` (pose frame, e.g. every scan's returns) as light grey dots, each
/// track's trajectory (its rows in time order) as a line in its id's colour with a circle at its
/// first row and a filled disc of its last radius at its last row. Throws InputError when the
/// options are invalid or when there is nothing to draw (no point and no row).
cv::Mat RenderTracksFigure(const std::vector<Vec2>& points_m, const std::vector<io::TrackRecord>& rows,
                           const TrackFigureOptions& options = {});

/// RenderTracksFigure written to `png` atomically (io::WritePng).
void WriteTracksFigure(const std::filesystem::path& png, const std::vector<Vec2>& points_m,
                       const std::vector<io::TrackRecord>& rows, const TrackFigureOptions& options = {});

}  // namespace fusion::track
