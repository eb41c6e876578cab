#include "daemon/core/calibration_record.h"

#include <cmath>
#include <ctime>

namespace ptzcal::daemon {
namespace {

using nlohmann::json;

json IntrinsicsJson(const calib::Intrinsics& k) {
  return {{"fx", k.fx}, {"fy", k.fy}, {"skew", k.skew}, {"cx", k.cx}, {"cy", k.cy}};
}

bool ReadNumber(const json& j, const char* key, double* out, std::string* err, const std::string& where) {
  auto it = j.find(key);
  if (it == j.end() || !it->is_number()) {
    *err = where + "." + key + ": expected a number";
    return false;
  }
  *out = it->get<double>();
  if (!std::isfinite(*out)) {
    *err = where + "." + key + ": not finite";
    return false;
  }
  return true;
}

bool ReadIntrinsics(const json& j, calib::Intrinsics* k, std::string* err, const std::string& where) {
  if (!j.is_object()) {
    *err = where + ": expected an object";
    return false;
  }
  return ReadNumber(j, "fx", &k->fx, err, where) && ReadNumber(j, "fy", &k->fy, err, where) &&
         ReadNumber(j, "skew", &k->skew, err, where) && ReadNumber(j, "cx", &k->cx, err, where) &&
         ReadNumber(j, "cy", &k->cy, err, where);
}

double HeadTerm(const calib::HeadGeometry& g, int i) {
  switch (i) {
    case 0: return g.pan_scale;
    case 1: return g.tilt_scale;
    case 2: return g.tilt_offset_deg;
    case 3: return g.collimation_deg;
    case 4: return g.trunnion_deg;
    default: return g.camera_roll_deg;
  }
}

double* HeadTermPtr(calib::HeadGeometry& g, int i) {
  switch (i) {
    case 0: return &g.pan_scale;
    case 1: return &g.tilt_scale;
    case 2: return &g.tilt_offset_deg;
    case 3: return &g.collimation_deg;
    case 4: return &g.trunnion_deg;
    default: return &g.camera_roll_deg;
  }
}

}  // namespace

json ToJson(const HeadRecord& h) {
  json j = json::object();
  json sd = json::object();
  json unpinned = json::object();
  for (int i = 0; i < calib::kNumHeadTerms; ++i) {
    const char* name = calib::kHeadTermNames[i];
    if (h.Pinned(i)) {
      j[name] = HeadTerm(h.geometry, i);
      sd[name] = *h.uncertainty[i].stddev;
    } else {
      j[name] = nullptr;
      sd[name] = nullptr;
      unpinned[name] = h.uncertainty[i].reason.empty() ? "not estimated" : h.uncertainty[i].reason;
    }
  }
  j["stddev"] = sd;
  if (!unpinned.empty()) j["unpinned"] = unpinned;
  return j;
}

std::expected<HeadRecord, std::string> HeadRecordFromJson(const json& j) {
  if (!j.is_object()) return std::unexpected(std::string("calibration.head: expected an object"));
  HeadRecord h;
  auto sd = j.find("stddev");
  if (sd == j.end() || !sd->is_object()) return std::unexpected(std::string("calibration.head.stddev: expected an object"));
  auto unpinned = j.find("unpinned");
  for (int i = 0; i < calib::kNumHeadTerms; ++i) {
    const char* name = calib::kHeadTermNames[i];
    auto v = j.find(name);
    auto s = sd->find(name);
    if (v == j.end() || s == sd->end()) return std::unexpected(std::string("calibration.head.") + name + ": missing");
    if (v->is_null()) {
      if (!s->is_null()) return std::unexpected(std::string("calibration.head.stddev.") + name + ": must be null with its term");
      h.uncertainty[i].reason = "not estimated";
      if (unpinned != j.end() && unpinned->is_object())
        if (auto r = unpinned->find(name); r != unpinned->end() && r->is_string()) h.uncertainty[i].reason = r->get<std::string>();
      continue;  // the ideal value stands in
    }
    if (!v->is_number() || !std::isfinite(v->get<double>()))
      return std::unexpected(std::string("calibration.head.") + name + ": expected a number or null");
    if (!s->is_number() || !std::isfinite(s->get<double>()) || s->get<double>() < 0)
      return std::unexpected(std::string("calibration.head.stddev.") + name + ": expected a non-negative number");
    *HeadTermPtr(h.geometry, i) = v->get<double>();
    h.uncertainty[i].stddev = s->get<double>();
  }
  if (!(h.geometry.pan_scale > 0) || !(h.geometry.tilt_scale > 0))
    return std::unexpected(std::string("calibration.head: scales must be positive"));
  return h;
}

json ToJson(const ZoomCalibration& z) {
  json coeffs = json::array();
  for (int i = 0; i < calib::NumDistortionCoeffs(z.distortion.model); ++i) coeffs.push_back(z.distortion.coeffs[i]);
  json d{{"model", calib::ToString(z.distortion.model)}, {"coeffs", coeffs}};
  if (z.distortion.model == calib::DistortionModel::kPiecewise) d["r2"] = z.distortion.r2;
  json j = IntrinsicsJson(z.intrinsics);
  j["zoom"] = z.zoom;
  j["zoom_raw"] = z.zoom_raw;
  j["distortion"] = d;
  j["stddev"] = IntrinsicsJson(z.stddev);
  j["rms_px"] = z.rms_px;
  j["frames"] = z.frames;
  j["pan_scale"] = z.pan_scale;
  j["tilt_scale"] = z.tilt_scale;
  return j;
}

json ToJson(const CalibrationRecord& r) {
  json zooms = json::array();
  for (const ZoomCalibration& z : r.zooms) zooms.push_back(ToJson(z));
  json j{{"schema_version", kCalibrationSchemaVersion},
         {"sequence", r.sequence},
         {"job", r.job},
         {"committed_at", r.committed_at},
         {"image_size", {r.image_size.width, r.image_size.height}},
         {"zooms", zooms}};
  if (r.head) j["head"] = ToJson(*r.head);
  return j;
}

std::expected<CalibrationRecord, std::string> CalibrationRecordFromJson(const json& j) {
  std::string err;
  if (!j.is_object()) return std::unexpected("calibration: expected an object");
  auto v = j.find("schema_version");
  if (v == j.end() || !v->is_number_integer() || v->get<int>() != kCalibrationSchemaVersion)
    return std::unexpected("calibration.schema_version: expected " + std::to_string(kCalibrationSchemaVersion));
  CalibrationRecord r;
  auto seq = j.find("sequence");
  auto job = j.find("job");
  if (seq == j.end() || !seq->is_number_integer()) return std::unexpected("calibration.sequence: expected an integer");
  if (job == j.end() || !job->is_number_integer()) return std::unexpected("calibration.job: expected an integer");
  r.sequence = seq->get<int64_t>();
  r.job = job->get<int64_t>();
  if (auto t = j.find("committed_at"); t != j.end() && t->is_string()) r.committed_at = t->get<std::string>();
  auto size = j.find("image_size");
  if (size == j.end() || !size->is_array() || size->size() != 2 || !(*size)[0].is_number_integer() ||
      !(*size)[1].is_number_integer())
    return std::unexpected("calibration.image_size: expected [width, height]");
  r.image_size = {(*size)[0].get<int>(), (*size)[1].get<int>()};
  auto zooms = j.find("zooms");
  if (zooms == j.end() || !zooms->is_array()) return std::unexpected("calibration.zooms: expected an array");
  for (size_t i = 0; i < zooms->size(); ++i) {
    const json& z = (*zooms)[i];
    const std::string where = "calibration.zooms[" + std::to_string(i) + "]";
    ZoomCalibration c;
    if (!ReadIntrinsics(z, &c.intrinsics, &err, where)) return std::unexpected(err);
    if (!ReadNumber(z, "zoom", &c.zoom, &err, where) || !ReadNumber(z, "zoom_raw", &c.zoom_raw, &err, where) ||
        !ReadNumber(z, "rms_px", &c.rms_px, &err, where))
      return std::unexpected(err);
    if (auto s = z.find("stddev"); s != z.end() && !ReadIntrinsics(*s, &c.stddev, &err, where + ".stddev"))
      return std::unexpected(err);
    if (auto f = z.find("frames"); f != z.end() && f->is_number_integer()) c.frames = f->get<int>();
    if (auto p = z.find("pan_scale"); p != z.end() && p->is_number()) c.pan_scale = p->get<double>();
    if (auto t = z.find("tilt_scale"); t != z.end() && t->is_number()) c.tilt_scale = t->get<double>();
    auto d = z.find("distortion");
    if (d == z.end() || !d->is_object()) return std::unexpected(where + ".distortion: expected an object");
    auto m = d->find("model");
    if (m == d->end() || !m->is_string()) return std::unexpected(where + ".distortion.model: expected a string");
    auto model = calib::ParseDistortionModel(m->get<std::string>());
    if (!model) return std::unexpected(where + ".distortion.model: unknown model '" + m->get<std::string>() + "'");
    c.distortion.model = *model;
    auto co = d->find("coeffs");
    const int n = calib::NumDistortionCoeffs(*model);
    if (co == d->end() || !co->is_array() || static_cast<int>(co->size()) != n)
      return std::unexpected(where + ".distortion.coeffs: expected " + std::to_string(n) + " numbers");
    for (int k = 0; k < n; ++k) {
      if (!(*co)[k].is_number()) return std::unexpected(where + ".distortion.coeffs: expected numbers");
      c.distortion.coeffs[k] = (*co)[k].get<double>();
    }
    if (*model == calib::DistortionModel::kPiecewise && !ReadNumber(*d, "r2", &c.distortion.r2, &err, where + ".distortion"))
      return std::unexpected(err);
    r.zooms.push_back(c);
  }
  // Added after schema 1's first records: absent in older files, which stay valid.
  if (auto h = j.find("head"); h != j.end() && !h->is_null()) {
    auto head = HeadRecordFromJson(*h);
    if (!head) return std::unexpected(head.error());
    r.head = *head;
  }
  return r;
}

std::string UtcTimestamp() {
  std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace ptzcal::daemon
