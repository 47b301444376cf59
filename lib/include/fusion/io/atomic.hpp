#pragma once
// Nothing half-written: outputs are written under a temporary name and renamed into place.
#include <filesystem>
#include <string>

namespace fusion::io {

/// Writes `text` to `path` atomically (path.tmp-<pid>, then rename).
void WriteTextFile(const std::filesystem::path& path, const std::string& text);
/// Reads a whole text file; Error (kInvalidInput) naming it when missing or unreadable.
std::string ReadTextFile(const std::filesystem::path& path);

/// An output directory built under a temporary sibling name (`OUT.partial-<pid>`) and moved to
/// its final name by Commit(). Destroyed without Commit() (an error, an exception), it removes
/// the temporary directory, so a failed run leaves no half-written OUT. An existing OUT is
/// replaced only at Commit().
class OutputDir {
 public:
  explicit OutputDir(const std::filesystem::path& final_path);
  ~OutputDir();
  OutputDir(const OutputDir&) = delete;
  OutputDir& operator=(const OutputDir&) = delete;

  /// Where to write now (the temporary directory).
  const std::filesystem::path& path() const { return tmp_; }
  const std::filesystem::path& final_path() const { return final_; }
  void Commit();

 private:
  std::filesystem::path final_, tmp_;
  bool committed_ = false;
};

}  // namespace fusion::io
