// libFuzzer target: a map_server map (io::ReadMap). The first byte picks what the input is:
// even, map.yaml (beside a valid 4 x 3 map.pgm); odd, the image (PGM or PNG bytes) of a valid
// map.yaml.
#include <string>

#include "fusion/io/map.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const auto dir = fusion::fuzz::Scratch() / "map";
  const std::string yaml =
      "image: map.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
      "occupied_thresh: 0.65\nfree_thresh: 0.196\n";
  const std::string pgm = std::string("P5\n4 3\n255\n") + std::string(12, '\xfe');
  const bool image = data[0] % 2 == 1;
  fusion::fuzz::WriteBytes(dir / "map.yaml",
                           image ? reinterpret_cast<const std::uint8_t*>(yaml.data()) : data + 1,
                           image ? yaml.size() : size - 1);
  fusion::fuzz::WriteBytes(dir / "map.pgm",
                           image ? data + 1 : reinterpret_cast<const std::uint8_t*>(pgm.data()),
                           image ? size - 1 : pgm.size());
  fusion::fuzz::ExpectReadOrError([&] { fusion::io::ReadMap(dir / "map.yaml"); });
  return 0;
}
