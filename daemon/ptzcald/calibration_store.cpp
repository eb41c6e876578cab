#include "daemon/ptzcald/calibration_store.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <system_error>

#include "calib/io/atomic_file.h"

namespace ptzcal::daemon {
namespace fs = std::filesystem;
namespace {

std::string HistoryName(int64_t sequence) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%08lld.json", static_cast<long long>(sequence));
  return buf;
}

std::expected<CalibrationRecord, std::string> ReadRecord(const std::string& path) {
  auto text = calib::io::ReadFile(path);
  if (!text) return std::unexpected(text.error().message);
  nlohmann::json j = nlohmann::json::parse(*text, nullptr, false);
  if (j.is_discarded()) return std::unexpected(path + ": not valid JSON");
  auto r = CalibrationRecordFromJson(j);
  if (!r) return std::unexpected(path + ": " + r.error());
  return r;
}

// History files, newest (highest sequence) first.
std::vector<fs::path> HistoryFiles(const std::string& dir) {
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(fs::path(dir) / "history", ec)) {
    const std::string name = e.path().filename().string();
    if (name.size() == 13 && name.ends_with(".json") &&
        std::all_of(name.begin(), name.begin() + 8, [](char c) { return c >= '0' && c <= '9'; }))
      files.push_back(e.path());
  }
  std::sort(files.begin(), files.end(), std::greater<>());
  return files;
}

}  // namespace

Result<CalibrationStore> CalibrationStore::Open(std::string directory, size_t keep_history) {
  CalibrationStore s;
  s.dir_ = std::move(directory);
  s.keep_history_ = std::max<size_t>(keep_history, 1);
  std::error_code ec;
  fs::create_directories(fs::path(s.dir_) / "history", ec);
  if (ec) return MakeError(Errc::kInternal, "state directory " + s.dir_ + ": " + ec.message());

  // A crash mid-write leaves "<name>.tmp.XXXXXX" files (calib/io/atomic_file.h): never served.
  for (const fs::path& d : {fs::path(s.dir_), fs::path(s.dir_) / "history"}) {
    for (const auto& e : fs::directory_iterator(d, ec))
      if (e.path().filename().string().find(".tmp.") != std::string::npos) fs::remove(e.path(), ec);
  }

  const std::string current_path = (fs::path(s.dir_) / "calibration.json").string();
  if (fs::exists(current_path)) {
    auto r = ReadRecord(current_path);
    if (r) {
      s.current_ = std::move(*r);
    } else {
      s.load_warning_ = r.error();
      for (const fs::path& h : HistoryFiles(s.dir_)) {
        if (auto hr = ReadRecord(h.string())) {
          s.current_ = std::move(*hr);
          s.load_warning_ += "; serving history entry " + h.filename().string();
          break;
        }
      }
    }
  }
  // The commit point is the rename of calibration.json; the history copy follows it. A crash in
  // between leaves the history one entry short: repair it.
  if (s.current_) {
    const fs::path h = fs::path(s.dir_) / "history" / HistoryName(s.current_->sequence);
    if (!fs::exists(h)) (void)calib::io::WriteFileAtomic(h.string(), ToJson(*s.current_).dump(2) + "\n");
  }
  return s;
}

Result<CalibrationRecord> CalibrationStore::Commit(CalibrationRecord record) {
  int64_t next = current_ ? current_->sequence + 1 : 1;
  // Never reuse a sequence that the history already holds (a commit whose current-file rename was
  // lost, e.g. on a full disk, may have left none; this is belt and braces).
  const auto files = HistoryFiles(dir_);
  if (!files.empty()) next = std::max<int64_t>(next, std::stoll(files.front().filename().string().substr(0, 8)) + 1);
  record.sequence = next;
  record.committed_at = UtcTimestamp();
  const std::string text = ToJson(record).dump(2) + "\n";
  if (auto w = calib::io::WriteFileAtomic((fs::path(dir_) / "calibration.json").string(), text); !w)
    return MakeError(Errc::kInternal, w.error().message);
  current_ = record;
  // Best effort: the commit has happened; a failed history copy is repaired at the next start.
  (void)calib::io::WriteFileAtomic((fs::path(dir_) / "history" / HistoryName(record.sequence)).string(), text);
  auto all = HistoryFiles(dir_);
  std::error_code ec;
  for (size_t i = keep_history_; i < all.size(); ++i) fs::remove(all[i], ec);
  return record;
}

std::vector<CalibrationRecord> CalibrationStore::History(size_t limit) const {
  std::vector<CalibrationRecord> out;
  for (const fs::path& h : HistoryFiles(dir_)) {
    if (out.size() >= limit) break;
    if (auto r = ReadRecord(h.string())) out.push_back(std::move(*r));
  }
  return out;
}

}  // namespace ptzcal::daemon
