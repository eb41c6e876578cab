#include "calib/io/matches_file.h"

#include <cmath>
#include <set>

#include "calib/io/atomic_file.h"
#include "calib/io/json_util.h"

namespace ptzcal::calib::io {
namespace {

using nlohmann::json;
using internal::ErrorList;

std::string Quoted(const std::string& s) { return "\"" + s + "\""; }

void CheckKeys(const json& obj, std::initializer_list<std::string_view> allowed,
               const std::string& prefix, const std::string& where, ErrorList* errors) {
  for (const auto& [key, value] : obj.items()) {
    bool known = false;
    for (std::string_view a : allowed) known = known || key == a;
    if (!known) errors->Add(prefix, where.empty() ? key : where + "." + key, "unknown field");
  }
}

std::optional<int> GetPositiveInt(const json& j, const std::string& prefix, const std::string& field,
                                  ErrorList* errors) {
  auto v = internal::GetNumber(j, prefix, field, errors);
  if (!v) return std::nullopt;
  if (*v != std::trunc(*v) || *v < 1 || *v > 1e6) {
    errors->Add(prefix, field, "expected a positive integer (at most 1000000), got " + j.dump());
    return std::nullopt;
  }
  return static_cast<int>(*v);
}

MatchProblem ParseProblem(const json& p, size_t index, ErrorList* errors) {
  MatchProblem problem;
  std::string prefix = "problems[" + std::to_string(index) + "]: ";
  if (!p.is_object()) {
    errors->Add("", "problems[" + std::to_string(index) + "]",
                "expected an object, got " + internal::DescribeType(p));
    return problem;
  }
  if (!p.contains("id")) {
    errors->Add(prefix, "id", "missing");
  } else if (auto id = internal::GetString(p["id"], prefix, "id", errors)) {
    problem.id = *id;
    prefix = "problems[" + std::to_string(index) + "] " + Quoted(*id) + ": ";
    if (id->empty()) errors->Add(prefix, "id", "must not be empty");
  }
  CheckKeys(p, {"id", "image_size", "frames", "pairs"}, prefix, "", errors);

  if (!p.contains("image_size")) {
    errors->Add(prefix, "image_size", "missing");
  } else if (const json& s = p["image_size"]; !s.is_array() || s.size() != 2) {
    errors->Add(prefix, "image_size",
                "expected [width, height], got " +
                    (s.is_array() ? "an array of " + std::to_string(s.size()) : internal::DescribeType(s)));
  } else {
    auto w = GetPositiveInt(s[0], prefix, "image_size[0]", errors);
    auto h = GetPositiveInt(s[1], prefix, "image_size[1]", errors);
    if (w && h) problem.image_size = {*w, *h};
  }

  std::set<std::string> ids;
  if (!p.contains("frames")) {
    errors->Add(prefix, "frames", "missing");
  } else if (!p["frames"].is_array()) {
    errors->Add(prefix, "frames", "expected an array, got " + internal::DescribeType(p["frames"]));
  } else {
    const json& frames = p["frames"];
    if (frames.size() < 2)
      errors->Add(prefix, "frames", "needs at least 2 frames, got " + std::to_string(frames.size()));
    for (size_t i = 0; i < frames.size(); ++i) {
      const json& f = frames[i];
      const std::string field = "frames[" + std::to_string(i) + "]";
      if (!f.is_object()) {
        errors->Add(prefix, field, "expected an object, got " + internal::DescribeType(f));
        continue;
      }
      CheckKeys(f, {"id", "pan_deg", "tilt_deg", "zoom"}, prefix, field, errors);
      MatchFrame frame;
      if (!f.contains("id")) {
        errors->Add(prefix, field + ".id", "missing");
      } else if (auto id = internal::GetString(f["id"], prefix, field + ".id", errors)) {
        frame.id = *id;
        if (id->empty()) errors->Add(prefix, field + ".id", "must not be empty");
        if (!ids.insert(*id).second) errors->Add(prefix, field + ".id", "duplicate frame id " + Quoted(*id));
      }
      for (const char* key : {"pan_deg", "tilt_deg"}) {
        if (!f.contains(key)) continue;
        auto v = internal::GetNumber(f[key], prefix, field + "." + key, errors);
        if (v && std::abs(*v) > 360.0) {
          errors->Add(prefix, field + "." + key, "out of range [-360, 360]: " + f[key].dump());
          v.reset();
        }
        (std::string_view(key) == "pan_deg" ? frame.pan_deg : frame.tilt_deg) = v;
      }
      if (f.contains("zoom")) frame.zoom = internal::GetNumber(f["zoom"], prefix, field + ".zoom", errors);
      problem.frames.push_back(std::move(frame));
    }
  }

  if (!p.contains("pairs")) {
    errors->Add(prefix, "pairs", "missing");
  } else if (!p["pairs"].is_array()) {
    errors->Add(prefix, "pairs", "expected an array, got " + internal::DescribeType(p["pairs"]));
  } else {
    const json& pairs = p["pairs"];
    if (pairs.empty()) errors->Add(prefix, "pairs", "needs at least 1 pair");
    for (size_t i = 0; i < pairs.size(); ++i) {
      const json& q = pairs[i];
      const std::string field = "pairs[" + std::to_string(i) + "]";
      if (!q.is_object()) {
        errors->Add(prefix, field, "expected an object, got " + internal::DescribeType(q));
        continue;
      }
      CheckKeys(q, {"from", "to", "points"}, prefix, field, errors);
      MatchPair pair;
      for (const char* key : {"from", "to"}) {
        const std::string kf = field + "." + key;
        if (!q.contains(key)) {
          errors->Add(prefix, kf, "missing");
          continue;
        }
        auto v = internal::GetString(q[key], prefix, kf, errors);
        if (!v) continue;
        if (!ids.contains(*v)) errors->Add(prefix, kf, "no frame has the id " + Quoted(*v));
        (std::string_view(key) == "from" ? pair.from : pair.to) = *v;
      }
      if (!pair.from.empty() && pair.from == pair.to)
        errors->Add(prefix, field, "pairs a frame with itself (" + Quoted(pair.from) + ")");
      if (!q.contains("points")) {
        errors->Add(prefix, field + ".points", "missing");
      } else if (!q["points"].is_array()) {
        errors->Add(prefix, field + ".points",
                    "expected an array, got " + internal::DescribeType(q["points"]));
      } else {
        const json& pts = q["points"];
        pair.points.reserve(pts.size());
        for (size_t k = 0; k < pts.size(); ++k) {
          const std::string pf = field + ".points[" + std::to_string(k) + "]";
          const json& row = pts[k];
          if (!row.is_array() || row.size() != 4) {
            errors->Add(prefix, pf,
                        "expected [u0, v0, u1, v1], got " +
                            (row.is_array() ? "an array of " + std::to_string(row.size())
                                            : internal::DescribeType(row)));
            continue;
          }
          Eigen::Vector4d x;
          bool good = true;
          for (int c = 0; c < 4; ++c) {
            auto v = internal::GetNumber(row[c], prefix, pf + "[" + std::to_string(c) + "]", errors);
            if (v) {
              x[c] = *v;
            } else {
              good = false;
            }
          }
          if (good) pair.points.push_back(x);
        }
      }
      problem.pairs.push_back(std::move(pair));
    }
  }
  return problem;
}

}  // namespace

int MatchProblem::FrameIndex(std::string_view frame_id) const {
  for (size_t i = 0; i < frames.size(); ++i)
    if (frames[i].id == frame_id) return static_cast<int>(i);
  return -1;
}

Result<MatchesFile> ParseMatches(std::string_view json_text) {
  auto parsed = internal::ParseJsonText(json_text, "matches file");
  if (!parsed) return std::unexpected(parsed.error());
  const json& root = *parsed;
  ErrorList errors;
  MatchesFile file;
  if (!root.is_object()) {
    errors.Add("", "(top level)", "expected an object, got " + internal::DescribeType(root));
  } else if (!root.contains("problems")) {
    errors.Add("", "problems", "missing");
  } else if (!root["problems"].is_array()) {
    errors.Add("", "problems", "expected an array, got " + internal::DescribeType(root["problems"]));
  } else {
    CheckKeys(root, {"problems"}, "", "", &errors);
    const json& problems = root["problems"];
    if (problems.empty()) errors.Add("", "problems", "is empty");
    std::set<std::string> ids;
    for (size_t i = 0; i < problems.size(); ++i) {
      MatchProblem p = ParseProblem(problems[i], i, &errors);
      if (!p.id.empty() && !ids.insert(p.id).second)
        errors.Add("problems[" + std::to_string(i) + "]: ", "id", "duplicate problem id \"" + p.id + "\"");
      file.problems.push_back(std::move(p));
    }
  }
  if (!errors.Empty()) return MakeError(Errc::kParse, errors.Join());
  return file;
}

Result<MatchesFile> ReadMatchesFile(const std::string& path) {
  auto text = ReadFile(path);
  if (!text) return std::unexpected(text.error());
  auto file = ParseMatches(*text);
  if (!file) return MakeError(file.error().code, path + ": " + file.error().message);
  return file;
}

std::string MatchesToJson(const MatchesFile& file) {
  // Written by hand around nlohmann's dumps so that a point row stays on one line: the files are
  // large and are read by people too.
  std::string out = "{\"problems\": [";
  for (size_t pi = 0; pi < file.problems.size(); ++pi) {
    const MatchProblem& p = file.problems[pi];
    out += pi ? ",\n {" : "\n {";
    out += "\"id\": " + json(p.id).dump() + ", \"image_size\": [" +
           std::to_string(p.image_size.width) + ", " + std::to_string(p.image_size.height) + "],\n";
    out += "  \"frames\": [";
    for (size_t fi = 0; fi < p.frames.size(); ++fi) {
      const MatchFrame& f = p.frames[fi];
      json jf = {{"id", f.id}};
      if (f.pan_deg) jf["pan_deg"] = internal::JsonNumber(*f.pan_deg);
      if (f.tilt_deg) jf["tilt_deg"] = internal::JsonNumber(*f.tilt_deg);
      if (f.zoom) jf["zoom"] = internal::JsonNumber(*f.zoom);
      out += (fi ? ",\n    " : "") + jf.dump();
    }
    out += "],\n  \"pairs\": [";
    for (size_t qi = 0; qi < p.pairs.size(); ++qi) {
      const MatchPair& q = p.pairs[qi];
      out += qi ? ",\n   {" : "\n   {";
      out += "\"from\": " + json(q.from).dump() + ", \"to\": " + json(q.to).dump() +
             ", \"points\": [";
      for (size_t k = 0; k < q.points.size(); ++k) {
        const Eigen::Vector4d& x = q.points[k];
        json row = {internal::JsonNumber(x[0]), internal::JsonNumber(x[1]),
                    internal::JsonNumber(x[2]), internal::JsonNumber(x[3])};
        out += (k ? ",\n     " : "\n     ") + row.dump();
      }
      out += "]}";
    }
    out += "]}";
  }
  out += "]}\n";
  return out;
}

}  // namespace ptzcal::calib::io
