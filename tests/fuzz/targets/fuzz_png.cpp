// libFuzzer target: the PNG reader (io::PngReader, which holds the IHDR against the bytes before
// allocating) and the IHDR peek (io::PngDimensions).
#include <opencv2/core.hpp>

#include "fusion/io/images.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = fusion::fuzz::Scratch() / "image.png";
  fusion::fuzz::WriteBytes(path, data, size);
  fusion::fuzz::ExpectReadOrError([&] { fusion::io::PngDimensions(path); });
  fusion::fuzz::ExpectReadOrError([&] {
    cv::Mat image;
    fusion::io::PngReader().Read(path, &image);
  });
  return 0;
}
