#include "daemon/core/config.h"

#include <toml++/toml.h>

#include <cmath>
#include <fstream>
#include <optional>
#include <set>
#include <sstream>
#include <variant>

#include "drivers/registry/registry.h"

namespace ptzcal::daemon {
namespace {

class Reader {
 public:
  explicit Reader(std::string origin) : origin_(std::move(origin)) {}

  void Fail(const std::string& key, const std::string& what) {
    errors_ << origin_ << ": " << key << ": " << what << "\n";
    failed_ = true;
  }
  bool failed() const { return failed_; }
  std::string errors() const {
    std::string s = errors_.str();
    if (!s.empty() && s.back() == '\n') s.pop_back();
    return s;
  }

  static std::string TypeName(const toml::node& n) {
    switch (n.type()) {
      case toml::node_type::string: return "string";
      case toml::node_type::integer: return "integer";
      case toml::node_type::floating_point: return "number";
      case toml::node_type::boolean: return "boolean";
      case toml::node_type::array: return "array";
      case toml::node_type::table: return "table";
      default: return "date/time";
    }
  }

  // Every key of a table must be known.
  void CheckKeys(const toml::table& t, const std::string& section, const std::set<std::string>& known) {
    for (const auto& [k, v] : t) {
      if (!known.count(std::string(k.str())))
        Fail(section + "." + std::string(k.str()), "unknown key");
    }
  }

  void Number(const toml::table& t, const std::string& section, const char* key, double* out,
              double min, double max) {
    const toml::node* n = t.get(key);
    if (!n) return;
    const std::string name = section + "." + key;
    double v;
    if (auto i = n->value_exact<int64_t>()) v = static_cast<double>(*i);
    else if (auto d = n->value_exact<double>()) v = *d;
    else return Fail(name, "expected a number, got " + TypeName(*n));
    if (!std::isfinite(v)) return Fail(name, "must be finite");
    if (v < min || v > max) {
      std::ostringstream os;
      os << "must be in [" << min << ", " << max << "], got " << v;
      return Fail(name, os.str());
    }
    *out = v;
  }

  void Integer(const toml::table& t, const std::string& section, const char* key, int* out,
               int64_t min, int64_t max) {
    const toml::node* n = t.get(key);
    if (!n) return;
    const std::string name = section + "." + key;
    auto i = n->value_exact<int64_t>();
    if (!i) return Fail(name, "expected an integer, got " + TypeName(*n));
    if (*i < min || *i > max)
      return Fail(name, "must be in [" + std::to_string(min) + ", " + std::to_string(max) +
                            "], got " + std::to_string(*i));
    *out = static_cast<int>(*i);
  }

  void Unsigned(const toml::table& t, const std::string& section, const char* key, unsigned* out) {
    int v = static_cast<int>(*out);
    Integer(t, section, key, &v, 0, 2147483647);
    *out = static_cast<unsigned>(v);
  }

  void Bool(const toml::table& t, const std::string& section, const char* key, bool* out) {
    const toml::node* n = t.get(key);
    if (!n) return;
    auto b = n->value_exact<bool>();
    if (!b) return Fail(section + "." + key, "expected true or false, got " + TypeName(*n));
    *out = *b;
  }

  void String(const toml::table& t, const std::string& section, const char* key, std::string* out,
              std::initializer_list<const char*> choices = {}) {
    const toml::node* n = t.get(key);
    if (!n) return;
    const std::string name = section + "." + key;
    auto s = n->value_exact<std::string>();
    if (!s) return Fail(name, "expected a string, got " + TypeName(*n));
    if (choices.size() > 0) {
      bool ok = false;
      std::string list;
      for (const char* c : choices) {
        ok = ok || *s == c;
        list += (list.empty() ? "" : ", ") + std::string(c);
      }
      if (!ok) return Fail(name, "'" + *s + "' is not one of " + list);
    }
    *out = *s;
  }

  void NumberArray(const toml::table& t, const std::string& section, const char* key,
                   std::vector<double>* out, double min, double max, size_t max_len) {
    const toml::node* n = t.get(key);
    if (!n) return;
    const std::string name = section + "." + key;
    const toml::array* a = n->as_array();
    if (!a) return Fail(name, "expected an array of numbers, got " + TypeName(*n));
    if (a->size() > max_len) return Fail(name, "at most " + std::to_string(max_len) + " entries");
    std::vector<double> v;
    for (size_t i = 0; i < a->size(); ++i) {
      const toml::node& e = *a->get(i);
      double d;
      if (auto x = e.value_exact<int64_t>()) d = static_cast<double>(*x);
      else if (auto y = e.value_exact<double>()) d = *y;
      else return Fail(name + "[" + std::to_string(i) + "]", "expected a number, got " + TypeName(e));
      if (!std::isfinite(d) || d < min || d > max) {
        std::ostringstream os;
        os << "must be in [" << min << ", " << max << "], got " << d;
        return Fail(name + "[" + std::to_string(i) + "]", os.str());
      }
      v.push_back(d);
    }
    *out = std::move(v);
  }

  const toml::table* Section(const toml::table& root, const char* name) {
    const toml::node* n = root.get(name);
    if (!n) return nullptr;
    if (!n->is_table()) {
      Fail(name, "expected a table ([" + std::string(name) + "]), got " + TypeName(*n));
      return nullptr;
    }
    return n->as_table();
  }

 private:
  std::string origin_;
  std::ostringstream errors_;
  bool failed_ = false;
};

// A TOML value as a driver option input (typed: the driver table checks the type).
std::optional<drivers::OptionInput> OptionInputOf(const toml::node& v) {
  if (auto s = v.value_exact<std::string>()) return drivers::OptionInput{drivers::OptionValue(*s)};
  if (auto i = v.value_exact<int64_t>()) return drivers::OptionInput{drivers::OptionValue(*i)};
  if (auto d = v.value_exact<double>()) return drivers::OptionInput{drivers::OptionValue(*d)};
  if (auto b = v.value_exact<bool>()) return drivers::OptionInput{drivers::OptionValue(*b)};
  // [min, max]: an array of two numbers.
  if (const auto* a = v.as_array(); a && a->size() == 2) {
    double ends[2];
    for (size_t i = 0; i < 2; ++i) {
      const toml::node& e = *a->get(i);
      if (auto d = e.value_exact<double>()) ends[i] = *d;
      else if (auto n = e.value_exact<int64_t>()) ends[i] = static_cast<double>(*n);
      else return std::nullopt;
    }
    return drivers::OptionInput{drivers::OptionValue(drivers::NumberRange{ends[0], ends[1]})};
  }
  return std::nullopt;
}

// The keys of `t` but `skip`, as option inputs; a key of no option type is failed here.
drivers::OptionInputs OptionInputsOf(const toml::table& t, const std::string& section,
                                     std::initializer_list<const char*> skip, Reader& r) {
  drivers::OptionInputs in;
  for (const auto& [k, v] : t) {
    const std::string key(k.str());
    bool skipped = false;
    for (const char* s : skip) skipped = skipped || key == s;
    if (skipped) continue;
    if (auto input = OptionInputOf(v)) in[key] = *input;
    else r.Fail(section + "." + key, "expected a string, number, boolean or [min, max], got " + Reader::TypeName(v));
  }
  return in;
}

std::string JoinNames(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

// [ptz] and [frames] against the driver table, then the rule between them. Both sections are
// read even when absent (the mock defaults), so the rule is checked on every file.
void ReadPtzAndFrames(const toml::table& root, Reader& r, Config* c) {
  bool ptz_ok = false, frames_ok = false;
  const drivers::PtzDriverSpec* driver = nullptr;
  const drivers::FrameSourceSpec* source = nullptr;
  drivers::OptionInputs ptz_in, frames_in;
  const toml::table* ptz = r.Section(root, "ptz");
  const toml::table* frames = r.Section(root, "frames");
  if (ptz) {
    if (const toml::node* n = ptz->get("driver"); n && !n->value_exact<std::string>())
      r.Fail("ptz.driver", "expected a string, got " + Reader::TypeName(*n));
    else if (n)
      c->ptz.driver = *n->value_exact<std::string>();
    ptz_in = OptionInputsOf(*ptz, "ptz", {"driver"}, r);
  }
  driver = drivers::FindPtzDriver(c->ptz.driver);
  if (!driver) {
    r.Fail("ptz.driver", "'" + c->ptz.driver + "' is not one of " + JoinNames(drivers::PtzDriverNames()));
  } else {
    auto v = drivers::ValidatePtzOptions(*driver, ptz_in);
    if (auto* issues = std::get_if<drivers::OptionIssues>(&v)) {
      for (const auto& i : *issues) r.Fail("ptz." + i.key, i.message);
    } else {
      c->ptz.options = std::get<drivers::OptionValues>(std::move(v));
      ptz_ok = true;
    }
  }

  if (frames) {
    r.String(*frames, "frames", "source", &c->frames.source);
    r.Integer(*frames, "frames", "grab_timeout_ms", &c->frames.grab_timeout_ms, 10, 60000);
    frames_in = OptionInputsOf(*frames, "frames", {"source", "grab_timeout_ms"}, r);
  }
  source = drivers::FindFrameSource(c->frames.source);
  if (!source) {
    r.Fail("frames.source", "'" + c->frames.source + "' is not one of " + JoinNames(drivers::FrameSourceNames()));
  } else {
    auto v = drivers::ValidateFrameOptions(*source, frames_in);
    if (auto* issues = std::get_if<drivers::OptionIssues>(&v)) {
      for (const auto& i : *issues) r.Fail("frames." + i.key, i.message);
    } else {
      c->frames.options = std::get<drivers::OptionValues>(std::move(v));
      frames_ok = true;
    }
  }

  if (ptz_ok && frames_ok) {
    if (auto why = drivers::CheckPairing(*driver, c->ptz.options, *source))
      r.Fail("frames.source", frames ? *why : "no [frames] section, so the default 'mock' frames: " + *why);
  }
}

// [mock]: the hidden true camera and head of the mock.
void ParseMockSection(Reader& r, const toml::table& t, MockSection* m) {
  r.CheckKeys(t, "mock", {"width", "height", "focal_wide_px", "focal_tele_px", "zoom_focal_table", "cx", "cy",
                          "principal_point_shift_px", "distortion", "distortion_coeffs",
                          "distortion_tele_coeffs", "pan_encoder_scale", "tilt_encoder_scale",
                          "tilt_encoder_offset_deg", "collimation_deg", "trunnion_deg", "camera_roll_deg",
                          "position_latency_ms", "backlash_deg", "max_speed_dps", "zoom_raw_max",
                          "noise_sigma", "seed", "panorama_width"});
  r.Integer(t, "mock", "width", &m->width, 16, 8192);
  r.Integer(t, "mock", "height", &m->height, 16, 8192);
  r.Number(t, "mock", "focal_wide_px", &m->focal_wide_px, 10, 1e6);
  r.Number(t, "mock", "focal_tele_px", &m->focal_tele_px, 10, 1e6);
  r.Number(t, "mock", "cx", &m->cx, 0, 8192);
  r.Number(t, "mock", "cy", &m->cy, 0, 8192);
  r.String(t, "mock", "distortion", &m->distortion, {"none", "poly", "analytic", "piecewise"});
  r.NumberArray(t, "mock", "distortion_coeffs", &m->distortion_coeffs, -10, 10, 3);
  r.NumberArray(t, "mock", "distortion_tele_coeffs", &m->distortion_tele_coeffs, -10, 10, 3);
  r.Number(t, "mock", "pan_encoder_scale", &m->pan_encoder_scale, 0.5, 2);
  r.Number(t, "mock", "tilt_encoder_scale", &m->tilt_encoder_scale, 0.5, 2);
  r.Number(t, "mock", "tilt_encoder_offset_deg", &m->tilt_encoder_offset_deg, -10, 10);
  r.Number(t, "mock", "collimation_deg", &m->collimation_deg, -10, 10);
  r.Number(t, "mock", "trunnion_deg", &m->trunnion_deg, -10, 10);
  r.Number(t, "mock", "camera_roll_deg", &m->camera_roll_deg, -45, 45);
  r.Number(t, "mock", "position_latency_ms", &m->position_latency_ms, 0, 10000);
  r.Number(t, "mock", "backlash_deg", &m->backlash_deg, 0, 5);
  r.Number(t, "mock", "max_speed_dps", &m->max_speed_dps, 0.1, 10000);
  r.Number(t, "mock", "zoom_raw_max", &m->zoom_raw_max, 1, 1e9);
  r.Number(t, "mock", "noise_sigma", &m->noise_sigma, 0, 100);
  r.Unsigned(t, "mock", "seed", &m->seed);
  r.Integer(t, "mock", "panorama_width", &m->panorama_width, 256, 16384);
  if (m->focal_tele_px < m->focal_wide_px) r.Fail("mock.focal_tele_px", "must not be below mock.focal_wide_px");

  std::vector<double> shift;
  r.NumberArray(t, "mock", "principal_point_shift_px", &shift, -8192, 8192, 2);
  if (t.get("principal_point_shift_px")) {
    if (shift.size() == 2) m->principal_point_shift_px = {shift[0], shift[1]};
    else if (!r.failed()) r.Fail("mock.principal_point_shift_px", "expected [dx, dy]");
  }
  if (t.get("distortion_tele_coeffs") && m->distortion_tele_coeffs.size() != m->distortion_coeffs.size())
    r.Fail("mock.distortion_tele_coeffs", "must have as many entries as mock.distortion_coeffs (" +
                                              std::to_string(m->distortion_coeffs.size()) + ")");

  if (const toml::node* n = t.get("zoom_focal_table")) {
    const std::string name = "mock.zoom_focal_table";
    const toml::array* a = n->as_array();
    if (!a) return r.Fail(name, "expected an array of [zoom, focal_px] pairs, got " + Reader::TypeName(*n));
    if (a->size() < 2 || a->size() > 64) return r.Fail(name, "needs 2 to 64 [zoom, focal_px] pairs");
    std::vector<std::pair<double, double>> table;
    for (size_t i = 0; i < a->size(); ++i) {
      const std::string entry = name + "[" + std::to_string(i) + "]";
      const toml::array* pair = a->get(i)->as_array();
      if (!pair || pair->size() != 2) return r.Fail(entry, "expected [zoom, focal_px]");
      double v[2];
      for (size_t j = 0; j < 2; ++j) {
        const toml::node& e = *pair->get(j);
        if (auto x = e.value_exact<int64_t>()) v[j] = static_cast<double>(*x);
        else if (auto y = e.value_exact<double>()) v[j] = *y;
        else return r.Fail(entry, "expected a number, got " + Reader::TypeName(e));
        if (!std::isfinite(v[j])) return r.Fail(entry, "must be finite");
      }
      if (v[0] < 0.0 || v[0] > 1.0) return r.Fail(entry, "zoom must be in [0, 1]");
      if (v[1] < 10.0 || v[1] > 1e6) return r.Fail(entry, "focal_px must be in [10, 1e+06]");
      if (i > 0 && !(v[0] > table.back().first)) return r.Fail(entry, "zoom must increase strictly");
      table.emplace_back(v[0], v[1]);
    }
    if (table.front().first != 0.0 || table.back().first != 1.0)
      return r.Fail(name, "must start at zoom 0 and end at zoom 1");
    const bool rising = table.back().second >= table.front().second;
    for (size_t i = 1; i < table.size(); ++i)
      if (rising ? table[i].second < table[i - 1].second : table[i].second > table[i - 1].second)
        return r.Fail(name + "[" + std::to_string(i) + "]", "focal_px must be monotone in zoom");
    m->zoom_focal_table = std::move(table);
    // The table is the focal law; the two end keys follow it, so nothing reads a stale value.
    m->focal_wide_px = m->zoom_focal_table.front().second;
    m->focal_tele_px = m->zoom_focal_table.back().second;
  }
}

}  // namespace

std::expected<Config, std::string> ParseConfig(const std::string& toml_text, const std::string& origin) {
  toml::table root;
  try {
    root = toml::parse(toml_text, origin);
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << origin << ":" << e.source().begin.line << ":" << e.source().begin.column << ": "
       << e.description();
    return std::unexpected(os.str());
  }

  Config c;
  Reader r(origin);
  r.CheckKeys(root, "", {"daemon", "ptz", "frames", "limits", "recalibration", "monitor", "telemetry", "mock"});

  if (const toml::table* t = r.Section(root, "daemon")) {
    r.CheckKeys(*t, "daemon", {"socket", "state_directory", "log_levels", "max_clients", "max_line_bytes"});
    r.String(*t, "daemon", "socket", &c.daemon.socket_path);
    r.String(*t, "daemon", "state_directory", &c.daemon.state_directory);
    r.String(*t, "daemon", "log_levels", &c.daemon.log_levels);
    r.Integer(*t, "daemon", "max_clients", &c.daemon.max_clients, 1, 1024);
    r.Integer(*t, "daemon", "max_line_bytes", &c.daemon.max_line_bytes, 1024, 16 << 20);
    if (c.daemon.socket_path.empty()) r.Fail("daemon.socket", "must not be empty");
    if (c.daemon.socket_path.size() >= 108) r.Fail("daemon.socket", "longer than a Unix socket path may be (107)");
    if (c.daemon.state_directory.empty()) r.Fail("daemon.state_directory", "must not be empty");
  }
  ReadPtzAndFrames(root, r, &c);
  if (const toml::table* t = r.Section(root, "limits")) {
    r.CheckKeys(*t, "limits", {"pan_min_deg", "pan_max_deg", "tilt_min_deg", "tilt_max_deg",
                               "zoom_min", "zoom_max", "max_continuous_ms"});
    r.Number(*t, "limits", "pan_min_deg", &c.limits.pan_min_deg, -360, 360);
    r.Number(*t, "limits", "pan_max_deg", &c.limits.pan_max_deg, -360, 360);
    r.Number(*t, "limits", "tilt_min_deg", &c.limits.tilt_min_deg, -180, 180);
    r.Number(*t, "limits", "tilt_max_deg", &c.limits.tilt_max_deg, -180, 180);
    r.Number(*t, "limits", "zoom_min", &c.limits.zoom_min, 0, 1);
    r.Number(*t, "limits", "zoom_max", &c.limits.zoom_max, 0, 1);
    r.Integer(*t, "limits", "max_continuous_ms", &c.limits.max_continuous_ms, 100, 3600000);
  }
  if (c.limits.pan_min_deg >= c.limits.pan_max_deg) r.Fail("limits.pan_min_deg", "must be below limits.pan_max_deg");
  if (c.limits.tilt_min_deg >= c.limits.tilt_max_deg) r.Fail("limits.tilt_min_deg", "must be below limits.tilt_max_deg");
  if (c.limits.zoom_min > c.limits.zoom_max) r.Fail("limits.zoom_min", "must not exceed limits.zoom_max");

  if (const toml::table* t = r.Section(root, "recalibration")) {
    r.CheckKeys(*t, "recalibration", {"zoom_settings", "poses_per_zoom", "overlap", "distortion",
                                      "prior_sigma_deg", "max_rms_px", "max_focal_change",
                                      "settle_timeout_ms", "settle_interval_ms", "approach_deg",
                                      "principal_point_sigma_px"});
    r.NumberArray(*t, "recalibration", "zoom_settings", &c.recalibration.zoom_settings, 0, 1, 32);
    r.Integer(*t, "recalibration", "poses_per_zoom", &c.recalibration.poses_per_zoom, 2, 64);
    r.Number(*t, "recalibration", "overlap", &c.recalibration.overlap, 0.1, 0.9);
    r.String(*t, "recalibration", "distortion", &c.recalibration.distortion,
             {"none", "poly", "analytic", "piecewise"});
    r.Number(*t, "recalibration", "prior_sigma_deg", &c.recalibration.prior_sigma_deg, 0, 90);
    r.Number(*t, "recalibration", "principal_point_sigma_px", &c.recalibration.principal_point_sigma_px, 0, 100000);
    r.Number(*t, "recalibration", "max_rms_px", &c.recalibration.max_rms_px, 0.01, 100);
    r.Number(*t, "recalibration", "max_focal_change", &c.recalibration.max_focal_change, 0.001, 10);
    r.Integer(*t, "recalibration", "settle_timeout_ms", &c.recalibration.settle_timeout_ms, 100, 600000);
    r.Integer(*t, "recalibration", "settle_interval_ms", &c.recalibration.settle_interval_ms, 0, 60000);
    r.Number(*t, "recalibration", "approach_deg", &c.recalibration.approach_deg, 0, 10);
    if (c.recalibration.zoom_settings.empty())
      r.Fail("recalibration.zoom_settings", "needs at least one zoom setting");
  }
  for (size_t i = 0; i < c.recalibration.zoom_settings.size(); ++i) {
    const double z = c.recalibration.zoom_settings[i];
    if (z < c.limits.zoom_min || z > c.limits.zoom_max)
      r.Fail("recalibration.zoom_settings[" + std::to_string(i) + "]", "outside [limits.zoom_min, limits.zoom_max]");
  }
  if (const toml::table* t = r.Section(root, "monitor")) {
    r.CheckKeys(*t, "monitor", {"enabled", "drift_threshold_px", "action", "min_interval_s"});
    r.Bool(*t, "monitor", "enabled", &c.monitor.enabled);
    r.Number(*t, "monitor", "drift_threshold_px", &c.monitor.drift_threshold_px, 0.01, 1000);
    r.String(*t, "monitor", "action", &c.monitor.action, {"warn", "recalibrate"});
    r.Integer(*t, "monitor", "min_interval_s", &c.monitor.min_interval_s, 0, 86400 * 365);
  }
  if (const toml::table* t = r.Section(root, "telemetry")) {
    r.CheckKeys(*t, "telemetry", {"textfile", "interval_s"});
    r.String(*t, "telemetry", "textfile", &c.telemetry.textfile);
    r.Integer(*t, "telemetry", "interval_s", &c.telemetry.interval_s, 1, 86400);
    // node_exporter reads only *.prom files, and a relative path would depend on the daemon's
    // working directory.
    if (!c.telemetry.textfile.empty() && c.telemetry.textfile[0] != '/')
      r.Fail("telemetry.textfile", "must be an absolute path");
    else if (!c.telemetry.textfile.empty() && !c.telemetry.textfile.ends_with(".prom"))
      r.Fail("telemetry.textfile", "must end in .prom (node_exporter's textfile collector reads only those)");
  }
  if (const toml::table* t = r.Section(root, "mock")) ParseMockSection(r, *t, &c.mock);
  if (r.failed()) return std::unexpected(r.errors());
  return c;
}

std::expected<Config, std::string> LoadConfig(const std::string& path) {
  std::ifstream in(path);
  if (!in) return std::unexpected(path + ": cannot open");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return std::unexpected(path + ": read error");
  return ParseConfig(ss.str(), path);
}

}  // namespace ptzcal::daemon
