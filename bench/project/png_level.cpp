// Rewrites PNG files in place at another zlib level (io::PngWriteOptions::compression_level), to
// measure what the level of a log's depth payloads costs fusion-project (bench/README.md):
//   cp -r LOG LOG0 && find LOG0 -name '*.png' | xargs build/bin/png_level 0
// Level 0 writes gray images as the cheapest PNG to decode: every row filtered None and stored
// (uncompressed) deflate blocks (io::WritePng); decoding them is a copy, the Adler-32 and the
// byte swap. "stored-none" is accepted as another name for 0 (what this tool called it before
// io::WritePng wrote unfiltered rows at level 0).
#include <cstdlib>
#include <iostream>
#include <string>

#include <opencv2/core/mat.hpp>

#include "fusion/io/cli.hpp"
#include "fusion/io/images.hpp"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: png_level LEVEL FILE.png...  (LEVEL: -1 = OpenCV's default, 0..9; stored-none = 0)\n";
    return 2;
  }
  return fusion::io::RunTool("png_level", [&] {
    const std::string level = argv[1];
    fusion::io::PngWriteOptions options;
    options.compression_level = level == "stored-none" ? 0 : std::atoi(argv[1]);
    fusion::io::PngReader reader;
    cv::Mat image;
    for (int i = 2; i < argc; ++i) {
      reader.Read(argv[i], &image);
      fusion::io::WritePng(argv[i], image, options);
    }
    return 0;
  });
}
