#pragma once
// What every libFuzzer target of the readers shares: a scratch folder per process (the readers
// take paths), and the one rule they check: a reader given any bytes returns or throws
// fusion::Error (bad input, exit 2 or 3). Anything else escapes to libFuzzer and is a finding:
// fusion::InternalError (a broken invariant), another exception (std::bad_alloc, yaml-cpp,
// OpenCV, std::filesystem), or what AddressSanitizer and UBSan see.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "fusion/core/error.hpp"

namespace fusion::fuzz {

inline const std::filesystem::path& Scratch() {
  static const std::filesystem::path dir = [] {
    const auto d = std::filesystem::temp_directory_path() / ("fusion_fuzz_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

inline void WriteBytes(const std::filesystem::path& path, const std::uint8_t* data, std::size_t size) {
  std::filesystem::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
}

/// Runs `read`; fusion::Error is the expected answer to bad bytes, anything else propagates.
template <typename F>
void ExpectReadOrError(F&& read) {
  try {
    read();
  } catch (const fusion::Error&) {
  }
}

}  // namespace fusion::fuzz
