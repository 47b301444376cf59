// libFuzzer target: the CSV stream readers (io/streams.hpp). The first byte picks the reader,
// the rest is the stream's data.csv.
#include "fusion/io/streams.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const auto dir = fusion::fuzz::Scratch() / "stream";
  fusion::fuzz::WriteBytes(dir / "data.csv", data + 1, size - 1);
  fusion::fuzz::ExpectReadOrError([&] {
    switch (data[0] % 7) {
      case 0:
        fusion::io::ReadScanStream(dir);
        break;
      case 1:
        fusion::io::ReadPoseStream(dir);
        break;
      case 2:
        fusion::io::ReadOdometryStream(dir);
        break;
      case 3:
        fusion::io::ReadCmdVelStream(dir);
        break;
      case 4:
        fusion::io::ReadImageStream(dir);
        break;
      case 5:
        fusion::io::ReadTrackStream(dir);
        break;
      default:
        fusion::io::ReadStreamTimestamps(dir);
        break;
    }
  });
  return 0;
}
