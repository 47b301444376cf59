// libFuzzer target: rig.yaml (io::ParseRig) and the rig checker on what it accepts.
#include <string>

#include "fusion/io/rig.hpp"
#include "fusion/io/rig_check.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  fusion::fuzz::ExpectReadOrError([&] {
    const fusion::io::Rig rig = fusion::io::ParseRig(text, "rig.yaml");
    fusion::io::CheckRig(rig);
  });
  return 0;
}
