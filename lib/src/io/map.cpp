#include "fusion/io/map.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "fusion/core/error.hpp"
#include "fusion/io/atomic.hpp"
#include "fusion/io/images.hpp"
#include "fusion/io/yaml.hpp"

namespace fusion::io {
namespace fs = std::filesystem;

Eigen::Vector2i OccupancyGrid::CellOf(const Vec2& p_map) const {
  const Vec2 p = origin.inverse().transform(p_map);
  return {static_cast<int>(std::floor(p.x() / resolution_m)), static_cast<int>(std::floor(p.y() / resolution_m))};
}

Vec2 OccupancyGrid::CellCenter(int col, int row) const {
  return origin.transform(Vec2((col + 0.5) * resolution_m, (row + 0.5) * resolution_m));
}

namespace {
// A PGM's header (P2 or P5: magic, width, height, maxval, '#' comments between them) against the
// file's size, before the decoder allocates the image it claims: P5 holds every sample (two
// bytes above maxval 255), P2 at least two characters a sample. Other files: nothing to check.
void CheckPgmSize(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  char head[1024] = {};
  in.read(head, sizeof head);
  const std::string h(head, static_cast<std::size_t>(in.gcount()));
  if (h.size() < 2 || h[0] != 'P' || (h[1] != '2' && h[1] != '5')) return;
  std::size_t pos = 2;
  std::string token[3];  // width, height, maxval as written
  for (std::string& t : token) {
    while (pos < h.size() && (std::isspace(static_cast<unsigned char>(h[pos])) || h[pos] == '#'))
      pos = h[pos] == '#' ? std::min(h.size(), h.find('\n', pos)) : pos + 1;
    const std::size_t start = pos;
    while (pos < h.size() && std::isdigit(static_cast<unsigned char>(h[pos]))) ++pos;
    // OpenCV's decoder would print its own complaint on stderr before failing: say it here.
    if (pos == start)
      throw InputError(path.string() + ": not a PGM header (P" + std::string(1, h[1]) +
                       ", then width, height and maxval as decimal numbers)");
    t = h.substr(start, pos - start);
  }
  // More than 15 digits is absurd anyway (and would not convert exactly).
  const auto number = [](const std::string& t) { return t.size() > 15 ? 1e300 : std::stod(t); };
  if (number(token[0]) < 1 || number(token[1]) < 1 || number(token[2]) < 1 || number(token[2]) > 65535)
    throw InputError(path.string() + ": the PGM header claims " + token[0] + "x" + token[1] +
                     " pixels of maxval " + token[2] +
                     " (width and height at least 1, maxval in [1, 65535])");
  std::error_code ec;
  const double bytes = static_cast<double>(fs::file_size(path, ec));
  const double sample_bytes = h[1] == '2' ? 2.0 : (number(token[2]) > 255 ? 2.0 : 1.0);
  if (!ec && number(token[0]) * number(token[1]) * sample_bytes > bytes)
    throw InputError(path.string() + ": the PGM header claims " + token[0] + "x" + token[1] +
                     " pixels, more than its " + std::to_string(static_cast<std::uint64_t>(bytes)) +
                     " bytes can hold");
}
}  // namespace

OccupancyGrid ReadMap(const fs::path& yaml_path, MapMetadata* metadata) {
  const std::string where = yaml_path.string();
  StrictMap y(LoadYamlFile(yaml_path), where);
  MapMetadata md;
  md.image = y.Required<std::string>("image");
  md.resolution_m = y.Required<double>("resolution");
  if (!(md.resolution_m >= MapMetadata::kMinResolutionM && md.resolution_m <= MapMetadata::kMaxResolutionM))
    throw InputError(y.WhereKey("resolution") + ": must be in [0.001, 100] m");
  const auto origin = y.Required<std::vector<double>>("origin");
  if (origin.size() != 3) throw InputError(y.WhereKey("origin") + ": expected [x, y, yaw]");
  if (!std::isfinite(origin[0]) || !std::isfinite(origin[1]) || !std::isfinite(origin[2]))
    throw InputError(y.WhereKey("origin") + ": must be finite");
  md.origin = {origin[0], origin[1], origin[2]};
  // map_server reads negate as an int (0/1); accept booleans too.
  const YAML::Node neg = y.Has("negate") ? y.Node("negate") : YAML::Node();
  if (neg) {
    try {
      md.negate = neg.as<int>() != 0;
    } catch (const YAML::Exception&) {
      md.negate = As<bool>(neg, y.WhereKey("negate"));
    }
  }
  md.occupied_thresh = y.Required<double>("occupied_thresh");
  if (!(md.occupied_thresh >= 0.0 && md.occupied_thresh <= 1.0))
    throw InputError(y.WhereKey("occupied_thresh") + ": must be in [0, 1]");
  md.free_thresh = y.Required<double>("free_thresh");
  if (!(md.free_thresh >= 0.0 && md.free_thresh <= 1.0))
    throw InputError(y.WhereKey("free_thresh") + ": must be in [0, 1]");
  if (md.free_thresh > md.occupied_thresh)
    throw InputError(y.WhereKey("free_thresh") + ": must not exceed occupied_thresh");
  const auto mode = y.Get<std::string>("mode", "trinary");
  if (mode == "trinary") md.mode = MapMode::kTrinary;
  else if (mode == "scale") md.mode = MapMode::kScale;
  else if (mode == "raw") md.mode = MapMode::kRaw;
  else throw InputError(y.WhereKey("mode") + ": expected trinary, scale or raw, got '" + mode + "'");
  y.Finish();

  fs::path image_path = md.image;
  if (image_path.is_relative()) image_path = yaml_path.parent_path() / image_path;
  // map_server (image_loader.cpp) on SDL's surface: the mean of the colour channels as a double;
  // with an alpha channel, trinary mode averages alpha in too, while scale mode leaves it out and
  // reads a fully transparent pixel (alpha 0) as unknown.
  RequireExists(image_path, "file");
  CheckPgmSize(image_path);
  // As cv::imread(IMREAD_UNCHANGED) decodes it, with a PNG's IHDR checked against its bytes first.
  cv::Mat img;
  PngReader().Read(image_path, &img);
  if (img.depth() != CV_8U) throw InputError(image_path.string() + ": a map image must have 8-bit channels");
  const int channels = img.channels();
  const bool has_alpha = channels == 2 || channels == 4;
  const int averaged = (has_alpha && md.mode != MapMode::kTrinary) ? channels - 1 : channels;

  OccupancyGrid g;
  g.width = img.cols;
  g.height = img.rows;
  g.resolution_m = md.resolution_m;
  g.origin = md.origin;
  g.data.resize(static_cast<size_t>(g.width) * g.height);
  for (int row = 0; row < g.height; ++row) {
    const uint8_t* src = img.ptr<uint8_t>(g.height - 1 - row);  // image top row = map's last row
    for (int col = 0; col < g.width; ++col) {
      const uint8_t* p = src + static_cast<size_t>(col) * channels;
      int sum = 0;
      for (int k = 0; k < averaged; ++k) sum += p[k];
      double v = static_cast<double>(sum) / averaged;
      const bool transparent = has_alpha && p[channels - 1] == 0;
      if (md.negate) v = 255.0 - v;
      int8_t out;
      if (md.mode == MapMode::kRaw) {
        const int raw = static_cast<int>(v);
        out = static_cast<int8_t>(raw > 100 ? -1 : raw);  // raw: values above 100 are not occupancies
      } else {
        const double occ = (255.0 - v) / 255.0;
        if (occ > md.occupied_thresh) out = 100;
        else if (occ < md.free_thresh) out = 0;
        else if (md.mode == MapMode::kTrinary || transparent) out = -1;
        else out = static_cast<int8_t>(1 + 98 * (occ - md.free_thresh) / (md.occupied_thresh - md.free_thresh));
      }
      g.data[static_cast<size_t>(row) * g.width + col] = out;
    }
  }
  if (metadata) *metadata = md;
  return g;
}

namespace {
// map_server's YAML keys, and mode when it is not trinary.
std::string MapYamlText(const std::string& image, const MapMetadata& md) {
  std::ostringstream y;
  y.precision(10);
  y << "image: " << image << "\n"
    << "resolution: " << md.resolution_m << "\n"
    << "origin: [" << md.origin.x << ", " << md.origin.y << ", " << md.origin.theta << "]\n"
    << "negate: " << (md.negate ? 1 : 0) << "\n"
    << "occupied_thresh: " << md.occupied_thresh << "\n"
    << "free_thresh: " << md.free_thresh << "\n";
  if (md.mode == MapMode::kScale) y << "mode: scale\n";
  if (md.mode == MapMode::kRaw) y << "mode: raw\n";
  return y.str();
}
}  // namespace

void WriteMapImage(const fs::path& yaml_path, int width, int height, const std::vector<uint8_t>& pixels,
                   const MapMetadata& md) {
  FUSION_CHECK(pixels.size() == static_cast<size_t>(width) * height, "pixel count != width * height");
  cv::Mat img(height, width, CV_8UC1);
  for (int row = 0; row < height; ++row)
    std::copy_n(pixels.data() + static_cast<size_t>(row) * width, width, img.ptr<uint8_t>(height - 1 - row));
  fs::path pgm = yaml_path;
  pgm.replace_extension(".pgm");
  WritePng(pgm, img);  // the encoder follows the extension: binary PGM (P5)
  WriteTextFile(yaml_path, MapYamlText(pgm.filename().string(), md));
}

void WriteScaleMapImage(const fs::path& yaml_path, int width, int height, const std::vector<uint8_t>& pixels,
                        const std::vector<uint8_t>& known, const MapMetadata& md) {
  FUSION_CHECK(pixels.size() == static_cast<size_t>(width) * height, "pixel count != width * height");
  FUSION_CHECK(known.size() == pixels.size(), "known count != pixel count");
  FUSION_CHECK(md.mode == MapMode::kScale, "WriteScaleMapImage writes mode: scale maps");
  cv::Mat img(height, width, CV_8UC4);
  for (int row = 0; row < height; ++row) {
    cv::Vec4b* dst = img.ptr<cv::Vec4b>(height - 1 - row);
    for (int col = 0; col < width; ++col) {
      const size_t i = static_cast<size_t>(row) * width + col;
      // map_server tests the thresholds before alpha: an unknown pixel needs a colour between
      // them (mid-grey) for its alpha 0 to count.
      const uint8_t v = known[i] ? pixels[i] : 127;
      dst[col] = cv::Vec4b(v, v, v, known[i] ? 255 : 0);
    }
  }
  fs::path png = yaml_path;
  png.replace_extension(".png");
  WritePng(png, img);
  WriteTextFile(yaml_path, MapYamlText(png.filename().string(), md));
}

void WriteMap(const fs::path& yaml_path, const OccupancyGrid& grid) {
  std::vector<uint8_t> px(grid.data.size());
  for (size_t i = 0; i < px.size(); ++i) {
    const int v = grid.data[i];
    px[i] = v < 0 ? 205 : (v >= 65 ? 0 : (v <= 19 ? 254 : 205));
  }
  MapMetadata md;
  md.resolution_m = grid.resolution_m;
  md.origin = grid.origin;
  WriteMapImage(yaml_path, grid.width, grid.height, px, md);
}

}  // namespace fusion::io
