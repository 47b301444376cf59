#include "fusion/rosbag2/bag.hpp"

#include <sqlite3.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <map>

#include "fusion/core/error.hpp"
#include "fusion/io/yaml.hpp"
#include "fusion/rosbag2/mcap.hpp"
#include "rosbag2/mcap_internal.hpp"

namespace fs = std::filesystem;

namespace fusion::rosbag2 {

namespace {

constexpr char kSqliteMagic[] = "SQLite format 3";  // 16 bytes with its NUL

enum class Storage { kMcap, kSqlite, kUnknown };

Storage Sniff(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  char head[16] = {};
  in.read(head, sizeof head);
  const auto n = in.gcount();
  if (n >= static_cast<std::streamsize>(kMcapMagicSize) && std::memcmp(head, kMcapMagic, kMcapMagicSize) == 0)
    return Storage::kMcap;
  if (n == 16 && std::memcmp(head, kSqliteMagic, 16) == 0) return Storage::kSqlite;
  if (file.extension() == ".mcap") return Storage::kMcap;  // the reader then says what is wrong
  if (file.extension() == ".db3") return Storage::kSqlite;
  return Storage::kUnknown;
}

// One .db3 file.
class SqliteFile {
 public:
  explicit SqliteFile(const fs::path& path) : path_(path) {
    if (!fs::is_regular_file(path)) throw InputError(path.string() + ": no such file");
    if (sqlite3_open_v2(path.string().c_str(), &db_, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) Fail("cannot open");
  }
  ~SqliteFile() {
    if (payload_) sqlite3_finalize(payload_);
    sqlite3_close(db_);
  }
  SqliteFile(const SqliteFile&) = delete;
  SqliteFile& operator=(const SqliteFile&) = delete;

  struct Topic {
    std::int64_t id;
    std::string name, type, format, qos;
  };
  std::vector<Topic> Topics() {
    std::vector<Topic> out;
    const bool has_qos = HasColumn("topics", "offered_qos_profiles");
    Query(std::string("SELECT id, name, type, serialization_format") + (has_qos ? ", offered_qos_profiles" : "") +
              " FROM topics ORDER BY id",
          [&](sqlite3_stmt* s) {
            out.push_back({sqlite3_column_int64(s, 0), Text(s, 1), Text(s, 2), Text(s, 3), has_qos ? Text(s, 4) : ""});
          });
    return out;
  }
  // type -> (encoding, definition), from Iron's message_definitions table when there is one.
  std::map<std::string, std::pair<std::string, std::string>> Definitions() {
    std::map<std::string, std::pair<std::string, std::string>> out;
    if (!HasTable("message_definitions")) return out;
    Query("SELECT topic_type, encoding, encoded_message_definition FROM message_definitions",
          [&](sqlite3_stmt* s) { out[Text(s, 0)] = {Text(s, 1), Text(s, 2)}; });
    return out;
  }
  struct Row {
    std::int64_t id, topic_id, timestamp;
  };
  std::vector<Row> Messages() {
    std::vector<Row> out;
    Query("SELECT id, topic_id, timestamp FROM messages ORDER BY timestamp, id", [&](sqlite3_stmt* s) {
      out.push_back({sqlite3_column_int64(s, 0), sqlite3_column_int64(s, 1), sqlite3_column_int64(s, 2)});
    });
    return out;
  }
  std::string_view Payload(std::int64_t id) {
    if (!payload_ && sqlite3_prepare_v2(db_, "SELECT data FROM messages WHERE id = ?", -1, &payload_, nullptr) != SQLITE_OK)
      Fail("messages table");
    sqlite3_reset(payload_);
    sqlite3_bind_int64(payload_, 1, id);
    if (sqlite3_step(payload_) != SQLITE_ROW) Fail("message row id " + std::to_string(id));
    const void* blob = sqlite3_column_blob(payload_, 0);
    const int n = sqlite3_column_bytes(payload_, 0);
    buffer_.assign(static_cast<const char*>(blob ? blob : ""), static_cast<std::size_t>(std::max(n, 0)));
    return buffer_;
  }
  const fs::path& path() const { return path_; }

 private:
  [[noreturn]] void Fail(const std::string& what) const {
    std::string why = db_ ? sqlite3_errmsg(db_) : "sqlite";
    // SQLite reports some damage as "out of memory" (a record whose header claims more than the
    // page holds): its own quick check then says what is wrong, for the file is what is bad.
    if (db_ && sqlite3_errcode(db_) == SQLITE_NOMEM) {
      std::string check;
      sqlite3_stmt* s = nullptr;
      if (sqlite3_prepare_v2(db_, "PRAGMA quick_check(1)", -1, &s, nullptr) == SQLITE_OK &&
          sqlite3_step(s) == SQLITE_ROW)
        check = Text(s, 0);
      if (s) sqlite3_finalize(s);
      const std::string prefix = "*** in database main ***\n";
      if (check.rfind(prefix, 0) == 0) check.erase(0, prefix.size());
      std::replace(check.begin(), check.end(), '\n', ' ');
      if (check != "ok")
        why = "the file is damaged (SQLite's quick check: " + (check.empty() ? why : check) + ")";
    }
    throw InputError(path_.string() + ": " + what + ": " + why + " (not a readable rosbag2 SQLite bag)");
  }
  static std::string Text(sqlite3_stmt* s, int col) {
    const unsigned char* t = sqlite3_column_text(s, col);
    return t ? std::string(reinterpret_cast<const char*>(t)) : std::string();
  }
  template <typename F>
  void Query(const std::string& sql, F&& row) {
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &s, nullptr) != SQLITE_OK) Fail(sql);
    int rc;
    while ((rc = sqlite3_step(s)) == SQLITE_ROW) row(s);
    sqlite3_finalize(s);
    if (rc != SQLITE_DONE) Fail(sql);
  }
  bool HasTable(const std::string& table) {
    bool found = false;
    Query("SELECT name FROM sqlite_master WHERE type='table' AND name='" + table + "'", [&](sqlite3_stmt*) { found = true; });
    return found;
  }
  bool HasColumn(const std::string& table, const std::string& column) {
    bool found = false;
    Query("PRAGMA table_info(" + table + ")", [&](sqlite3_stmt* s) { found = found || Text(s, 1) == column; });
    return found;
  }

  fs::path path_;
  sqlite3* db_ = nullptr;
  sqlite3_stmt* payload_ = nullptr;
  std::string buffer_;
};

class FileBag : public Bag {
 public:
  explicit FileBag(fs::path path) : path_(std::move(path)) {}

  void AddFile(const fs::path& file, Storage storage) {
    const std::uint32_t file_index = static_cast<std::uint32_t>(files_.size());
    files_.emplace_back();
    File& f = files_.back();
    if (storage == Storage::kMcap) {
      f.mcap = McapReader::Open(file);
      for (const auto& w : f.mcap->warnings()) warnings_.push_back(w);
      std::map<std::uint16_t, std::uint32_t> channel_topic;
      for (const auto& [id, ch] : f.mcap->channels()) {
        BagTopic t;
        t.name = ch.topic;
        t.serialization_format = ch.message_encoding;
        if (ch.schema_id != 0) {
          const McapSchema& s = f.mcap->schemas().at(ch.schema_id);
          t.type = s.name;
          t.schema_encoding = s.encoding;
          t.schema_data = s.data;
        }
        const auto qos = ch.metadata.find("offered_qos_profiles");
        if (qos != ch.metadata.end()) t.offered_qos_profiles = qos->second;
        t.where = file.string() + ": channel record " + ChannelWhere(ch);
        channel_topic[id] = AddTopic(t);
      }
      const auto& refs = f.mcap->messages();
      for (std::size_t i = 0; i < refs.size(); ++i) {
        const std::uint32_t topic = channel_topic.at(refs[i].channel_id);
        ++topics_[topic].messages;
        messages_.push_back({refs[i].log_time, topic, file_index, i});
      }
    } else {
      f.sqlite = std::make_unique<SqliteFile>(file);
      const auto defs = f.sqlite->Definitions();
      std::map<std::int64_t, std::uint32_t> topic_of;
      for (const auto& row : f.sqlite->Topics()) {
        BagTopic t;
        t.name = row.name;
        t.type = row.type;
        t.serialization_format = row.format;
        t.offered_qos_profiles = row.qos;
        const auto d = defs.find(row.type);
        if (d != defs.end()) {
          t.schema_encoding = d->second.first;
          t.schema_data = d->second.second;
        }
        t.where = file.string() + ": topics row id " + std::to_string(row.id);
        topic_of[row.id] = AddTopic(t);
      }
      for (const auto& row : f.sqlite->Messages()) {
        const auto it = topic_of.find(row.topic_id);
        if (it == topic_of.end())
          throw InputError(file.string() + ": messages row id " + std::to_string(row.id) + " has topic_id " +
                           std::to_string(row.topic_id) + ", which the topics table does not list");
        if (row.timestamp < 0)
          throw InputError(file.string() + ": messages row id " + std::to_string(row.id) + ": negative timestamp");
        ++topics_[it->second].messages;
        messages_.push_back({static_cast<std::uint64_t>(row.timestamp), it->second, file_index,
                             static_cast<std::uint64_t>(row.id)});
      }
    }
  }
  void Finish() {
    std::stable_sort(messages_.begin(), messages_.end(),
                     [](const BagMessageRef& a, const BagMessageRef& b) { return a.time_ns < b.time_ns; });
  }

  const fs::path& path() const override { return path_; }
  const std::vector<BagTopic>& topics() const override { return topics_; }
  const std::vector<BagMessageRef>& messages() const override { return messages_; }
  const std::vector<std::string>& warnings() const override { return warnings_; }
  std::string_view Payload(const BagMessageRef& ref) override {
    File& f = files_.at(ref.file);
    if (f.mcap) return f.mcap->Payload(f.mcap->messages().at(ref.key));
    return f.sqlite->Payload(static_cast<std::int64_t>(ref.key));
  }
  std::string Where(const BagMessageRef& ref) const override {
    const File& f = files_.at(ref.file);
    if (f.mcap) return f.mcap->Where(f.mcap->messages().at(ref.key));
    return f.sqlite->path().string() + ": messages row id " + std::to_string(ref.key);
  }

 private:
  struct File {
    std::unique_ptr<McapReader> mcap;
    std::unique_ptr<SqliteFile> sqlite;
  };
  std::uint32_t AddTopic(const BagTopic& t) {
    for (std::uint32_t i = 0; i < topics_.size(); ++i) {
      if (topics_[i].name != t.name) continue;
      if (topics_[i].type != t.type)
        throw InputError(t.where + ": topic " + t.name + " carries two types (" + topics_[i].type + ", " + t.type + ")");
      return i;
    }
    topics_.push_back(t);
    return static_cast<std::uint32_t>(topics_.size() - 1);
  }

  fs::path path_;
  std::vector<File> files_;
  std::vector<BagTopic> topics_;
  std::vector<BagMessageRef> messages_;
  std::vector<std::string> warnings_;
};

}  // namespace

bool Bag::Recognises(const fs::path& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) return fs::is_regular_file(path / "metadata.yaml", ec);
  if (path.filename() == "metadata.yaml") return true;
  if (!fs::is_regular_file(path, ec)) return path.extension() == ".mcap" || path.extension() == ".db3";
  return Sniff(path) != Storage::kUnknown;
}

std::unique_ptr<Bag> Bag::Open(const fs::path& path) {
  std::error_code ec;
  fs::path metadata;
  if (fs::is_directory(path, ec)) metadata = path / "metadata.yaml";
  else if (path.filename() == "metadata.yaml") metadata = path;
  auto bag = std::make_unique<FileBag>(path);
  if (metadata.empty()) {
    if (!fs::is_regular_file(path, ec)) throw InputError(path.string() + ": no such bag file or directory");
    const Storage s = Sniff(path);
    if (s == Storage::kUnknown) throw InputError(path.string() + ": offset 0: neither an MCAP nor a SQLite (.db3) file");
    bag->AddFile(path, s);
  } else {
    if (!fs::is_regular_file(metadata, ec)) throw InputError(path.string() + ": a rosbag2 directory needs a metadata.yaml");
    const YAML::Node root = io::LoadYamlFile(metadata);
    const YAML::Node info = root["rosbag2_bagfile_information"];
    const std::string where = metadata.string() + ": rosbag2_bagfile_information";
    if (!info || !info.IsMap()) throw InputError(where + ": missing (not a rosbag2 metadata.yaml)");
    const YAML::Node files = info["relative_file_paths"];
    if (!files || !files.IsSequence() || files.size() == 0)
      throw InputError(where + ".relative_file_paths: missing or empty");
    const YAML::Node compression = info["compression_format"];
    if (compression && compression.IsScalar() && !compression.as<std::string>().empty())
      throw InputError(where + ".compression_format: '" + compression.as<std::string>() +
                       "': rosbag2's file and message compression are not supported (decompress with `ros2 bag "
                       "convert`; MCAP's own chunk compression is)");
    const fs::path dir = metadata.parent_path();
    for (std::size_t i = 0; i < files.size(); ++i) {
      const fs::path file = dir / io::As<std::string>(files[i], where + ".relative_file_paths[" + std::to_string(i) + "]");
      if (!fs::is_regular_file(file, ec))
        throw InputError(where + ".relative_file_paths[" + std::to_string(i) + "]: " + file.string() + " does not exist");
      const Storage s = Sniff(file);
      if (s == Storage::kUnknown) throw InputError(file.string() + ": offset 0: neither an MCAP nor a SQLite (.db3) file");
      bag->AddFile(file, s);
    }
  }
  bag->Finish();
  return bag;
}

}  // namespace fusion::rosbag2
