// libFuzzer target: target.yaml (io::ParseTarget).
#include <string>

#include "fusion/io/target.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  fusion::fuzz::ExpectReadOrError([&] { fusion::io::ParseTarget(text, "target.yaml"); });
  return 0;
}
