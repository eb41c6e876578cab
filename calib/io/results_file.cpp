#include "calib/io/results_file.h"

#include <algorithm>
#include <cmath>

#include "calib/io/json_util.h"

namespace ptzcal::calib::io {
namespace {

using nlohmann::json;
using ojson = nlohmann::ordered_json;  // the writer keeps the documented field order
using internal::ErrorList;
using internal::JsonNumber;

bool Has(const std::vector<std::string>& v, std::string_view name) {
  return std::find(v.begin(), v.end(), name) != v.end();
}

json NumberOrNull(double v, bool unobservable) {
  if (unobservable || !std::isfinite(v)) return nullptr;
  return JsonNumber(v);
}

json StddevJson(const IntrinsicsStddev& s) {
  json j = json::object();
  const auto put = [&j](const char* name, const std::optional<double>& v) {
    if (v && std::isfinite(*v)) j[name] = JsonNumber(*v);
  };
  put("fx", s.fx);
  put("fy", s.fy);
  put("skew", s.skew);
  put("cx", s.cx);
  put("cy", s.cy);
  return j;
}

json DistortionJson(const Distortion& d, bool unobservable = false) {
  json j = {{"model", std::string(ToString(d.model))}};
  json c = json::array();
  for (int i = 0; i < NumDistortionCoeffs(d.model); ++i)
    c.push_back(unobservable ? json(nullptr) : JsonNumber(d.coeffs[i]));
  j["coefficients"] = std::move(c);
  if (d.model == DistortionModel::kPiecewise) j["r2"] = JsonNumber(d.r2);
  return j;
}

// Reads a number that may be null (unobservable); absent or wrong types are errors.
double NumberField(const json& obj, const char* key, const std::string& prefix,
                   const std::string& field, ErrorList* errors, bool allow_null) {
  if (!obj.contains(key)) {
    errors->Add(prefix, field + key, "missing");
    return 0.0;
  }
  if (allow_null && obj[key].is_null()) return 0.0;
  return internal::GetNumber(obj[key], prefix, field + key, errors).value_or(0.0);
}

std::optional<Distortion> ParseDistortion(const json& jd, const std::string& prefix,
                                          const std::string& field, ErrorList* errors) {
  Distortion d;
  std::optional<DistortionModel> model;
  if (jd.is_object() && jd.contains("model") && jd["model"].is_string())
    model = ParseDistortionModel(jd["model"].get<std::string>());
  if (!model) {
    errors->Add(prefix, field + "model", "expected none, poly, analytic or piecewise");
    return std::nullopt;
  }
  d.model = *model;
  const int n = NumDistortionCoeffs(d.model);
  if (!jd.contains("coefficients") || !jd["coefficients"].is_array() ||
      jd["coefficients"].size() != static_cast<size_t>(n)) {
    errors->Add(prefix, field + "coefficients", "expected " + std::to_string(n) + " numbers");
    return std::nullopt;
  }
  for (int c = 0; c < n; ++c)
    d.coeffs[c] = jd["coefficients"][c].is_null() ? 0.0 : internal::GetNumber(jd["coefficients"][c], prefix,
                                      field + "coefficients[" + std::to_string(c) + "]", errors)
                      .value_or(0.0);
  if (d.model == DistortionModel::kPiecewise) d.r2 = NumberField(jd, "r2", prefix, field, errors, false);
  return d;
}

}  // namespace

bool IsUnobservableName(std::string_view name) {
  for (std::string_view n : kUnobservableNames)
    if (n == name) return true;
  return false;
}

std::string ResultsToJson(const ResultsFile& file) {
  ojson results = ojson::array();
  for (const ProblemResult& r : file.results) {
    ojson jr = {{"id", r.id}, {"status", std::string(r.Status())}};
    if (!r.ok) {
      jr["error"] = r.error;
      if (!r.method.empty()) jr["method"] = r.method;
      results.push_back(std::move(jr));
      continue;
    }
    const bool no_focal = Has(r.unobservable, "focal");
    const bool no_fx = no_focal || Has(r.unobservable, "fx");
    const bool no_fy = no_focal || Has(r.unobservable, "fy");
    const bool no_skew = Has(r.unobservable, "skew");
    const bool no_pp = Has(r.unobservable, "principal_point");
    const bool no_rot = Has(r.unobservable, "rotation");
    const bool no_dist = Has(r.unobservable, "distortion");
    jr["method"] = r.method;
    jr["rms_px"] = NumberOrNull(r.rms_px, false);
    ojson frames = ojson::array();
    for (const FrameResult& f : r.frames) {
      ojson jf = {{"id", f.id},
                 {"fx", NumberOrNull(f.intrinsics.fx, no_fx)},
                 {"fy", NumberOrNull(f.intrinsics.fy, no_fy)},
                 {"skew", NumberOrNull(f.intrinsics.skew, no_skew)},
                 {"cx", NumberOrNull(f.intrinsics.cx, no_pp)},
                 {"cy", NumberOrNull(f.intrinsics.cy, no_pp)},
                 {"pan_deg", NumberOrNull(f.angles.pan_deg, no_rot)},
                 {"tilt_deg", NumberOrNull(f.angles.tilt_deg, no_rot)},
                 {"roll_deg", NumberOrNull(f.angles.roll_deg, no_rot)},
                 {"focal_ratio", NumberOrNull(f.focal_ratio, false)}};
      if (f.stddev) jf["stddev"] = StddevJson(*f.stddev);
      if (f.distortion) jf["distortion"] = DistortionJson(*f.distortion, no_dist);
      frames.push_back(std::move(jf));
    }
    jr["frames"] = std::move(frames);
    ojson unobservable = ojson::array();
    for (std::string_view n : kUnobservableNames)
      if (Has(r.unobservable, n)) unobservable.push_back(std::string(n));
    jr["unobservable"] = std::move(unobservable);
    if (r.distortion) jr["distortion"] = DistortionJson(*r.distortion, no_dist);
    ojson prior_dominated = ojson::array();
    for (const std::string& n : r.prior_dominated) prior_dominated.push_back(n);
    jr["prior_dominated"] = std::move(prior_dominated);
    ojson left_out = ojson::array();
    for (const LeftOutFrame& l : r.left_out) left_out.push_back(ojson{{"id", l.id}, {"reason", l.reason}});
    jr["left_out"] = std::move(left_out);
    if (r.termination) jr["termination"] = *r.termination;
    if (r.parallax) {
      const ParallaxReport& pa = *r.parallax;
      ojson jp = {{"estimated", pa.estimated},
                  {"test_strength", NumberOrNull(pa.test_strength, false)},
                  {"test_anisotropy", NumberOrNull(pa.test_anisotropy, false)}};
      if (pa.direction) jp["direction"] = {(*pa.direction)[0], (*pa.direction)[1], (*pa.direction)[2]};
      if (pa.estimated) {
        jp["direction_sd_deg"] = pa.direction_sd_deg ? ojson(*pa.direction_sd_deg) : ojson(nullptr);
        jp["max_offset_over_distance"] = NumberOrNull(pa.max_offset_over_distance, false);
        jp["median_offset_over_distance"] = NumberOrNull(pa.median_offset_over_distance, false);
      }
      jr["parallax"] = std::move(jp);
    }
    if (!r.warnings.empty()) jr["warnings"] = r.warnings;
    results.push_back(std::move(jr));
  }
  ojson root = {{"schema_version", file.schema_version}, {"results", std::move(results)}};
  return root.dump(2) + "\n";
}

Result<ResultsFile> ParseResults(std::string_view json_text) {
  auto parsed = internal::ParseJsonText(json_text, "results file");
  if (!parsed) return std::unexpected(parsed.error());
  const json& root = *parsed;
  ErrorList errors;
  ResultsFile file;
  if (!root.is_object() || !root.contains("results") || !root["results"].is_array())
    return MakeError(Errc::kParse, "results file: expected an object with a \"results\" array");
  if (root.contains("schema_version")) {
    auto v = internal::GetNumber(root["schema_version"], "", "schema_version", &errors);
    if (v) file.schema_version = static_cast<int>(*v);
    if (v && file.schema_version > kResultsSchemaVersion)
      errors.Add("", "schema_version",
                 "version " + std::to_string(file.schema_version) + " is newer than this reader (" +
                     std::to_string(kResultsSchemaVersion) + ")");
  }
  const json& results = root["results"];
  for (size_t i = 0; i < results.size(); ++i) {
    const json& jr = results[i];
    std::string prefix = "results[" + std::to_string(i) + "]: ";
    if (!jr.is_object()) {
      errors.Add(prefix, "(result)", "expected an object, got " + internal::DescribeType(jr));
      continue;
    }
    ProblemResult r;
    if (jr.contains("id")) {
      if (auto id = internal::GetString(jr["id"], prefix, "id", &errors)) {
        r.id = *id;
        prefix = "results[" + std::to_string(i) + "] \"" + r.id + "\": ";
      }
    } else {
      errors.Add(prefix, "id", "missing");
    }
    std::string status;
    if (jr.contains("status")) status = internal::GetString(jr["status"], prefix, "status", &errors).value_or("");
    if (status != "ok" && status != "not-converged" && status != "error") {
      errors.Add(prefix, "status", "expected \"ok\", \"not-converged\" or \"error\"");
      continue;
    }
    r.ok = status != "error";
    r.converged = status == "ok";
    if (jr.contains("method")) r.method = internal::GetString(jr["method"], prefix, "method", &errors).value_or("");
    if (!r.ok) {
      if (jr.contains("error")) r.error = internal::GetString(jr["error"], prefix, "error", &errors).value_or("");
      file.results.push_back(std::move(r));
      continue;
    }
    r.rms_px = NumberField(jr, "rms_px", prefix, "", &errors, true);
    if (jr.contains("unobservable") && jr["unobservable"].is_array()) {
      for (size_t k = 0; k < jr["unobservable"].size(); ++k) {
        const std::string field = "unobservable[" + std::to_string(k) + "]";
        auto n = internal::GetString(jr["unobservable"][k], prefix, field, &errors);
        if (n && !IsUnobservableName(*n)) errors.Add(prefix, field, "unknown name \"" + *n + "\"");
        if (n) r.unobservable.push_back(*n);
      }
    } else {
      errors.Add(prefix, "unobservable", "expected an array");
    }
    if (!jr.contains("frames") || !jr["frames"].is_array()) {
      errors.Add(prefix, "frames", "expected an array");
    } else {
      for (size_t k = 0; k < jr["frames"].size(); ++k) {
        const json& jf = jr["frames"][k];
        const std::string field = "frames[" + std::to_string(k) + "].";
        if (!jf.is_object()) {
          errors.Add(prefix, field, "expected an object");
          continue;
        }
        FrameResult f;
        if (jf.contains("id")) f.id = internal::GetString(jf["id"], prefix, field + "id", &errors).value_or("");
        f.intrinsics.fx = NumberField(jf, "fx", prefix, field, &errors, true);
        f.intrinsics.fy = NumberField(jf, "fy", prefix, field, &errors, true);
        f.intrinsics.skew = NumberField(jf, "skew", prefix, field, &errors, true);
        f.intrinsics.cx = NumberField(jf, "cx", prefix, field, &errors, true);
        f.intrinsics.cy = NumberField(jf, "cy", prefix, field, &errors, true);
        f.angles.pan_deg = NumberField(jf, "pan_deg", prefix, field, &errors, true);
        f.angles.tilt_deg = NumberField(jf, "tilt_deg", prefix, field, &errors, true);
        f.angles.roll_deg = NumberField(jf, "roll_deg", prefix, field, &errors, true);
        f.focal_ratio = jf.contains("focal_ratio") ? NumberField(jf, "focal_ratio", prefix, field, &errors, true) : 1.0;
        if (jf.contains("stddev") && jf["stddev"].is_object()) {
          IntrinsicsStddev s;
          const json& js = jf["stddev"];
          const auto get = [&](const char* key) -> std::optional<double> {
            if (!js.contains(key)) return std::nullopt;
            return internal::GetNumber(js[key], prefix, field + "stddev." + key, &errors);
          };
          s.fx = get("fx");
          s.fy = get("fy");
          s.skew = get("skew");
          s.cx = get("cx");
          s.cy = get("cy");
          f.stddev = s;
        }
        if (jf.contains("distortion"))
          f.distortion = ParseDistortion(jf["distortion"], prefix, field + "distortion.", &errors);
        r.frames.push_back(std::move(f));
      }
    }
    if (jr.contains("distortion")) r.distortion = ParseDistortion(jr["distortion"], prefix, "distortion.", &errors);
    if (jr.contains("termination"))
      r.termination = internal::GetString(jr["termination"], prefix, "termination", &errors);
    if (jr.contains("parallax") && jr["parallax"].is_object()) {
      const json& jp = jr["parallax"];
      ParallaxReport pa;
      const auto number = [&](const char* key) -> double {
        if (!jp.contains(key) || jp[key].is_null()) return 0.0;
        return internal::GetNumber(jp[key], prefix, std::string("parallax.") + key, &errors).value_or(0.0);
      };
      pa.estimated = jp.contains("estimated") && jp["estimated"].is_boolean() && jp["estimated"].get<bool>();
      pa.test_strength = number("test_strength");
      pa.test_anisotropy = number("test_anisotropy");
      if (jp.contains("direction") && jp["direction"].is_array() && jp["direction"].size() == 3) {
        std::array<double, 3> d{};
        for (size_t i = 0; i < 3; ++i)
          d[i] = internal::GetNumber(jp["direction"][i], prefix, "parallax.direction", &errors).value_or(0.0);
        pa.direction = d;
      }
      if (jp.contains("direction_sd_deg") && !jp["direction_sd_deg"].is_null())
        pa.direction_sd_deg = internal::GetNumber(jp["direction_sd_deg"], prefix, "parallax.direction_sd_deg", &errors);
      pa.max_offset_over_distance = number("max_offset_over_distance");
      pa.median_offset_over_distance = number("median_offset_over_distance");
      r.parallax = pa;
    }
    if (jr.contains("prior_dominated") && jr["prior_dominated"].is_array())
      for (const json& n : jr["prior_dominated"])
        if (n.is_string()) r.prior_dominated.push_back(n.get<std::string>());
    if (jr.contains("left_out") && jr["left_out"].is_array())
      for (const json& l : jr["left_out"])
        if (l.is_object() && l.contains("id") && l["id"].is_string())
          r.left_out.push_back({l["id"].get<std::string>(),
                                l.contains("reason") && l["reason"].is_string() ? l["reason"].get<std::string>() : ""});
    if (jr.contains("warnings") && jr["warnings"].is_array())
      for (const json& w : jr["warnings"])
        if (w.is_string()) r.warnings.push_back(w.get<std::string>());
    file.results.push_back(std::move(r));
  }
  if (!errors.Empty()) return MakeError(Errc::kParse, errors.Join());
  return file;
}

}  // namespace ptzcal::calib::io
