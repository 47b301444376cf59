#include "fusion/io/atomic.hpp"

#include <unistd.h>

#include <fstream>
#include <sstream>
#include <system_error>

#include "fusion/core/error.hpp"

namespace fusion::io {
namespace fs = std::filesystem;

namespace {
fs::path TempSibling(const fs::path& path, const char* tag) {
  return path.parent_path() / (path.filename().string() + tag + std::to_string(::getpid()));
}
}  // namespace

void WriteTextFile(const fs::path& path, const std::string& text) {
  if (!path.parent_path().empty()) {
    std::error_code ec;
    fs::create_directories(path.parent_path(), ec);
  }
  const fs::path tmp = TempSibling(path, ".tmp-");
  {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) throw InputError(path.string() + ": cannot write file");
    out << text;
    out.flush();
    if (!out) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw InputError(path.string() + ": write failed");
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw InputError(path.string() + ": cannot rename temporary file into place");
  }
}

std::string ReadTextFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot open file");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

OutputDir::OutputDir(const fs::path& final_path) : final_(final_path) {
  if (final_.filename().empty()) final_ = final_.parent_path();  // "out/" -> "out"
  tmp_ = TempSibling(final_, ".partial-");
  std::error_code ec;
  fs::remove_all(tmp_, ec);
  if (!final_.parent_path().empty()) fs::create_directories(final_.parent_path(), ec);
  if (!fs::create_directories(tmp_, ec) || ec)
    throw InputError(final_.string() + ": cannot create output directory");
}

OutputDir::~OutputDir() {
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(tmp_, ec);
  }
}

void OutputDir::Commit() {
  FUSION_CHECK(!committed_, "OutputDir committed twice");
  std::error_code ec;
  fs::path old;
  if (fs::exists(final_, ec)) {
    if (!fs::is_directory(final_, ec))
      throw InputError(final_.string() + ": exists and is not a directory");
    old = TempSibling(final_, ".old-");
    fs::remove_all(old, ec);
    fs::rename(final_, old, ec);
    if (ec) throw InputError(final_.string() + ": cannot replace the existing directory");
  }
  fs::rename(tmp_, final_, ec);
  if (ec) {
    if (!old.empty()) fs::rename(old, final_, ec);
    throw InputError(final_.string() + ": cannot move the output into place");
  }
  if (!old.empty()) fs::remove_all(old, ec);
  committed_ = true;
}

}  // namespace fusion::io
