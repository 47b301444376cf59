#include "fusion/io/atomic.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>
#include <system_error>

#include "fusion/core/error.hpp"

namespace fusion::io {
namespace fs = std::filesystem;

namespace {

// A name beside `path` that does not exist yet: nothing of the user's is ever reused or removed.
fs::path FreshSibling(const fs::path& path, const char* tag) {
  const std::string base = path.filename().string() + tag + std::to_string(::getpid());
  std::error_code ec;
  for (int n = 0;; ++n) {
    fs::path candidate = path.parent_path() / (n == 0 ? base : base + "-" + std::to_string(n));
    if (!fs::exists(fs::symlink_status(candidate, ec))) return candidate;
  }
}

// The path as the file system resolves it (symlinks of its existing part followed), so that
// `out`, `./out/` and a link to it compare equal.
fs::path Resolved(const fs::path& p) {
  std::error_code ec;
  fs::path r = fs::weakly_canonical(fs::absolute(p, ec), ec);
  if (ec) r = fs::absolute(p, ec).lexically_normal();
  if (!r.empty() && r.filename().empty()) r = r.parent_path();
  return r;
}

// `inner` is `outer` or lies below it, component by component.
bool IsWithin(const fs::path& inner, const fs::path& outer) {
  auto i = inner.begin();
  for (auto o = outer.begin(); o != outer.end(); ++o, ++i)
    if (i == inner.end() || *i != *o) return false;
  return true;
}

std::string Quoted(const fs::path& p) { return p.string(); }

// The relative paths of the regular files below `dir` (directories are walked, not listed); a
// symbolic link or special file makes the tree foreign (no tool writes one): `foreign` names it.
std::set<std::string> FilesBelow(const fs::path& dir, std::string* foreign) {
  std::set<std::string> files;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, fs::directory_options::none, ec), end; !ec && it != end;
       it.increment(ec)) {
    const fs::file_status st = it->symlink_status(ec);
    if (ec) break;
    if (fs::is_directory(st)) continue;
    const std::string rel = it->path().lexically_relative(dir).generic_string();
    if (!fs::is_regular_file(st)) {
      if (foreign->empty()) *foreign = rel;
      continue;
    }
    files.insert(rel);
  }
  if (ec && foreign->empty()) *foreign = "(unreadable: " + ec.message() + ")";
  return files;
}

std::string MarkerText(const std::string& tool, const std::set<std::string>& files) {
  std::string text = "# Written by " + tool +
                     ". The tool's next run with this folder as its output replaces it, but only\n"
                     "# while the folder holds nothing but the files listed here.\n"
                     "tool: " + tool + "\nfiles:\n";
  for (const std::string& f : files) text += f + "\n";
  return text;
}

// Why the existing directory `out` is not `tool`'s own earlier output ("" when it is, or empty).
std::string WhyNotOwnOutput(const fs::path& out, const std::string& tool) {
  std::string foreign;
  std::set<std::string> present = FilesBelow(out, &foreign);
  if (!foreign.empty()) return "holds " + foreign + ", which " + tool + " did not write";
  if (present.empty()) return "";
  std::ifstream in(out / kOutputMarker);
  if (!in) return "holds files " + tool + " did not write (" + *present.begin() + ")";
  std::string line, marker_tool;
  std::set<std::string> listed;
  bool in_files = false;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (!in_files && line.rfind("tool: ", 0) == 0) {
      marker_tool = line.substr(6);
    } else if (!in_files && line == "files:") {
      in_files = true;
    } else if (in_files) {
      listed.insert(line);
    }
  }
  if (marker_tool != tool)
    return "is the output of " + (marker_tool.empty() ? std::string("another program") : marker_tool) + ", not of " + tool;
  for (const std::string& f : present)
    if (f != kOutputMarker && !listed.count(f)) return "holds " + f + ", which " + tool + " did not write";
  return "";
}

}  // namespace

void WriteTextFile(const fs::path& path, const std::string& text) {
  if (!path.parent_path().empty()) {
    std::error_code ec;
    fs::create_directories(path.parent_path(), ec);
  }
  const fs::path tmp = FreshSibling(path, ".tmp-");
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

void RequireExists(const fs::path& path, const std::string& what) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (st.type() == fs::file_type::not_found) throw InputError(path.string() + ": " + what + " is missing");
  if (ec) throw InputError(path.string() + ": " + ec.message());
}

std::string ReadTextFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot open file (" + std::strerror(errno) + ")");
  // Read in pieces up to the cap: the size the file system reports may be 0 (a device, a pipe).
  std::string text;
  char buf[65536];
  while (in.read(buf, sizeof buf) || in.gcount() > 0) {
    text.append(buf, static_cast<std::size_t>(in.gcount()));
    if (text.size() > kMaxTextFileBytes)
      throw InputError(path.string() + ": larger than " + std::to_string(kMaxTextFileBytes >> 20) +
                       " MiB, not a text file this tool reads");
  }
  if (in.bad()) throw InputError(path.string() + ": cannot read file");
  return text;
}

namespace {
void CheckOutput(const fs::path& out_path, const OutputOptions& options, bool file_output) {
  if (out_path.empty()) throw InputError(options.flag + ": an output path is required");
  const fs::path out = Resolved(out_path);
  const std::string head = options.flag + " " + Quoted(out_path) + ": ";
  if (out == out.root_path()) throw InputError(head + "is a file system root; write the output in a folder of its own");
  // Inputs first: never overridable.
  for (const auto& [flag, path] : options.inputs) {
    if (path.empty()) continue;
    const fs::path in = Resolved(path);
    if (in == out) throw InputError(head + "is the input " + flag + " " + Quoted(path) + "; write the output elsewhere");
    if (IsWithin(in, out)) throw InputError(head + "contains the input " + flag + " " + Quoted(path) + "; write the output elsewhere");
    if (IsWithin(out, in)) throw InputError(head + "lies inside the input " + flag + " " + Quoted(path) + "; write the output elsewhere");
  }
  for (const auto& [flag, path] : options.siblings) {
    if (path.empty()) continue;
    const fs::path other = Resolved(path);
    if (other == out || IsWithin(other, out) || IsWithin(out, other))
      throw InputError(head + "and " + flag + " " + Quoted(path) + " must be separate folders, neither inside the other");
  }
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(out_path, ec);
  if (!fs::exists(st)) return;
  if (options.overwrite) {
    if (fs::is_directory(fs::status(out_path, ec)) || fs::is_regular_file(fs::status(out_path, ec))) return;
    throw InputError(head + "exists and is neither a folder nor a file");
  }
  if (file_output) throw InputError(head + "exists; choose another name or pass --overwrite to replace it");
  if (!fs::is_directory(fs::status(out_path, ec)))
    throw InputError(head + "exists and is not a folder; remove it, choose another path or pass --overwrite");
  const std::string why = WhyNotOwnOutput(out_path, options.tool);
  if (!why.empty())
    throw InputError(head + "exists and " + why + "; choose another folder or pass --overwrite to replace it");
}
}  // namespace

void CheckOutputPath(const fs::path& out, const OutputOptions& options) { CheckOutput(out, options, false); }

void CheckOutputFile(const fs::path& out, const OutputOptions& options) {
  std::error_code ec;
  if (fs::is_directory(out, ec)) throw InputError(options.flag + " " + out.string() + ": is a folder; give a file name");
  CheckOutput(out, options, true);
}

OutputDir::OutputDir(const fs::path& final_path, OutputOptions options) : final_(final_path), options_(std::move(options)) {
  if (final_.filename().empty()) final_ = final_.parent_path();  // "out/" -> "out"
  CheckOutputPath(final_, options_);
  std::error_code ec;
  if (!final_.parent_path().empty()) fs::create_directories(final_.parent_path(), ec);
  tmp_ = FreshSibling(final_, ".partial-");
  if (!fs::create_directory(tmp_, ec) || ec)
    throw InputError(options_.flag + " " + final_.string() + ": cannot create the output directory (" +
                     (ec ? ec.message() : std::string("exists")) + ")");
}

OutputDir::~OutputDir() {
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(tmp_, ec);
  }
}

void OutputDir::Commit() {
  FUSION_CHECK(!committed_, "OutputDir committed twice");
  {
    std::string foreign;
    const std::set<std::string> files = FilesBelow(tmp_, &foreign);
    WriteTextFile(tmp_ / kOutputMarker, MarkerText(options_.tool, files));
  }
  // Again at the end: the folder may have been created or filled while the tool ran.
  CheckOutputPath(final_, options_);
  std::error_code ec;
  fs::path old;
  if (fs::exists(fs::symlink_status(final_, ec))) {
    old = FreshSibling(final_, ".old-");
    fs::rename(final_, old, ec);
    if (ec) throw InputError(options_.flag + " " + final_.string() + ": cannot replace the existing output (" + ec.message() + ")");
  }
  fs::rename(tmp_, final_, ec);
  if (ec) {
    const std::string why = ec.message();
    if (!old.empty()) fs::rename(old, final_, ec);
    throw InputError(options_.flag + " " + final_.string() + ": cannot move the output into place (" + why + ")");
  }
  if (!old.empty()) fs::remove_all(old, ec);
  committed_ = true;
}

}  // namespace fusion::io
