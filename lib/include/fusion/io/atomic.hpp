#pragma once
// Nothing half-written, nothing lost: outputs are written under a temporary name and renamed
// into place, and a tool never replaces or deletes what it did not write.
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

namespace fusion::io {

/// Writes `text` to `path` atomically (path.tmp-<pid>, then rename).
void WriteTextFile(const std::filesystem::path& path, const std::string& text);
/// The largest text file (configuration, rig, world, ...) ReadTextFile reads: a bigger one, or
/// an endless one such as /dev/zero, is not read into memory but refused.
inline constexpr std::size_t kMaxTextFileBytes = std::size_t{16} << 20;  // 16 MiB
/// Reads a whole text file; Error (kInvalidInput) naming it when missing, unreadable or larger
/// than kMaxTextFileBytes.
std::string ReadTextFile(const std::filesystem::path& path);
/// Error (kInvalidInput) "PATH: <what> is missing" when nothing is at `path`, or naming what the
/// file system said when it cannot tell (a symlink loop, a name longer than it allows, no
/// permission); nothing when something is there.
void RequireExists(const std::filesystem::path& path, const std::string& what);

/// The marker every OutputDir leaves in the folder it writes: the tool's name and the list of
/// files it wrote. Only a folder whose marker names the same tool and which holds nothing but
/// the files listed is replaced without --overwrite.
inline constexpr const char* kOutputMarker = ".fusion-output";

/// What an output may replace, and what it must never touch.
struct OutputOptions {
  std::string tool = "fusion";  ///< written into the marker; an existing OUT is replaced only when its marker names this tool
  std::string flag = "--out";   ///< the flag or key the user named OUT with (messages)
  /// Every file or directory the run reads, each with the flag that named it ("--log", "--rig",
  /// ...). OUT may not be one of them, contain one or lie inside one: refused even with overwrite.
  std::vector<std::pair<std::string, std::filesystem::path>> inputs;
  /// Other outputs of the same run (e.g. fusion-sim's --truth beside --out): OUT may not be,
  /// contain or lie inside one of them either.
  std::vector<std::pair<std::string, std::filesystem::path>> siblings;
  /// Replace an existing OUT even when it is not recognisably this tool's earlier output
  /// (--overwrite). Never lets OUT replace an input.
  bool overwrite = false;
};

/// Checks that `out` may be written under `options` without losing anything: InputError
/// (exit 2) naming the flag and the path when OUT is, contains or lies inside an input or a
/// sibling output, is an existing file (unless overwrite), or is an existing non-empty
/// directory that is not this tool's own earlier output (unless overwrite).
void CheckOutputPath(const std::filesystem::path& out, const OutputOptions& options);
/// The same for an output file (a bag): an existing file is replaced only with overwrite, and a
/// folder at that path is refused.
void CheckOutputFile(const std::filesystem::path& out, const OutputOptions& options);

/// An output directory built under a temporary sibling name (`OUT.partial-<pid>-<n>`) and moved
/// to its final name by Commit(). Destroyed without Commit() (an error, an exception), it
/// removes the temporary directory, so a failed run leaves no half-written OUT. The constructor
/// runs CheckOutputPath (before any work is done); Commit() checks again (a folder may have
/// appeared meanwhile), writes the marker, and replaces an existing OUT only then.
class OutputDir {
 public:
  explicit OutputDir(const std::filesystem::path& final_path, OutputOptions options = {});
  ~OutputDir();
  OutputDir(const OutputDir&) = delete;
  OutputDir& operator=(const OutputDir&) = delete;

  /// Where to write now (the temporary directory).
  const std::filesystem::path& path() const { return tmp_; }
  const std::filesystem::path& final_path() const { return final_; }
  void Commit();

 private:
  std::filesystem::path final_, tmp_;
  OutputOptions options_;
  bool committed_ = false;
};

}  // namespace fusion::io
