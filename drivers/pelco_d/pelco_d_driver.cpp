#include "drivers/pelco_d/pelco_d_driver.h"

#include <algorithm>
#include <cmath>

namespace ptzcal::drivers {
namespace {

using pelco_d::Frame;
using pelco_d::Op;

long WrapCentideg(double centideg) {
  long v = std::lround(centideg) % 36000;
  return v < 0 ? v + 36000 : v;
}

double Unwrap(uint16_t word) {
  double v = word;
  return v > 18000.0 ? v - 36000.0 : v;
}

bool Finite(std::optional<double> v) { return !v || std::isfinite(*v); }

uint8_t SpeedCode(double fraction) {
  long c = std::lround(std::fabs(fraction) * pelco_d::kMaxSpeed);
  return static_cast<uint8_t>(std::clamp<long>(c, 1, pelco_d::kMaxSpeed));
}

}  // namespace

std::optional<PelcoDModel> FindPelcoDModel(const std::string& name) {
  PelcoDModel m;
  if (name == "generic") {
    m.preset_whitelist.clear();
    for (int p = 1; p <= 32; ++p) m.preset_whitelist.push_back(p);
    return m;
  }
  if (name == "bit-cctv") {
    m.name = name;
    m.tilt_sign = -1;
    m.tilt_deg = {-90.0, 5.0};
    for (int p = 1; p <= 32; ++p) m.preset_whitelist.push_back(p);
    return m;
  }
  if (name == "sim-dome") {
    m.name = name;
    m.pan_deg = {-180.0, 180.0};
    m.tilt_deg = {-90.0, 30.0};
    m.zoom_tele_raw = 0x8540;
    m.max_pan_dps = 120.0;
    m.max_tilt_dps = 90.0;
    for (int p = 1; p <= 32; ++p) m.preset_whitelist.push_back(p);
    return m;
  }
  return std::nullopt;
}

std::vector<std::string> PelcoDModelNames() { return {"generic", "bit-cctv", "sim-dome"}; }

uint16_t PelcoDDriver::PanWord(const PelcoDModel& m, double pan_deg) {
  return static_cast<uint16_t>(WrapCentideg(m.pan_sign * pan_deg * 100.0));
}
uint16_t PelcoDDriver::TiltWord(const PelcoDModel& m, double tilt_deg) {
  return static_cast<uint16_t>(WrapCentideg(m.tilt_sign * tilt_deg * 100.0));
}
double PelcoDDriver::PanDeg(const PelcoDModel& m, uint16_t word) { return m.pan_sign * Unwrap(word) / 100.0; }
double PelcoDDriver::TiltDeg(const PelcoDModel& m, uint16_t word) { return m.tilt_sign * Unwrap(word) / 100.0; }

PelcoDDriver::PelcoDDriver(PelcoDOptions options, SerialIo& io, Clock* clock)
    : options_(std::move(options)), clock_(clock ? clock : &MonotonicClock()), port_(options_.serial, io, clock_) {}

PelcoDDriver::~PelcoDDriver() { Close(); }

std::string PelcoDDriver::Name() const {
  return "pelco-d[" + options_.serial.path + "#" + std::to_string(options_.address) + "]";
}

Result<void> PelcoDDriver::Open() {
  std::lock_guard lock(mutex_);
  if (opened_) return {};
  if (options_.address == 0) return MakeError(Errc::kInvalidArgument, "Pelco-D address must be 1..255");
  if (options_.reply_timeout_ms < 1 || options_.query_retries < 0 || options_.deadman_ms < 0)
    return MakeError(Errc::kInvalidArgument, "Pelco-D timeouts must be positive");
  if (auto r = port_.Open(); !r) return r;
  opened_ = true;
  deadman_quit_ = false;
  if (options_.deadman_ms > 0) deadman_thread_ = std::thread([this] { DeadmanLoop(); });
  return {};
}

void PelcoDDriver::Close() {
  {
    std::lock_guard lock(mutex_);
    deadman_quit_ = true;
    deadman_deadline_.reset();
  }
  deadman_cv_.notify_all();
  if (deadman_thread_.joinable()) deadman_thread_.join();
  std::lock_guard lock(mutex_);
  port_.Close();
  opened_ = false;
}

bool PelcoDDriver::IsOpen() const {
  std::lock_guard lock(mutex_);
  return opened_;
}

int PelcoDDriver::deadman_stops() const {
  std::lock_guard lock(mutex_);
  return deadman_stops_;
}

PtzCapabilities PelcoDDriver::Capabilities() const {
  PtzCapabilities c;
  c.has_zoom = true;
  c.reports_position = options_.expect_replies && options_.model.reports_position;
  c.pan_deg = options_.model.pan_deg;
  c.tilt_deg = options_.model.tilt_deg;
  c.zoom_raw = {0.0, static_cast<double>(options_.model.zoom_tele_raw)};
  c.max_pan_speed_dps = options_.model.max_pan_dps;
  c.max_tilt_speed_dps = options_.model.max_tilt_dps;
  c.pan_step_deg = 0.01;
  c.tilt_step_deg = 0.01;
  return c;
}

Result<void> PelcoDDriver::Ready() {
  if (!opened_) return MakeError(Errc::kNotOpen, Name() + " is not open");
  return port_.EnsureOpen(clock_->After(options_.reconnect_wait_ms));
}

Result<void> PelcoDDriver::Send(const Frame& frame) {
  if (auto r = Ready(); !r) return r;
  auto bytes = frame.Bytes();
  // A frame takes 29 ms at 2400 baud; allow ten times that.
  int ms = std::max(50, 10 * 70000 / options_.serial.baud);
  return port_.WriteAll(bytes, clock_->After(ms));
}

Result<uint16_t> PelcoDDriver::QueryOnce(Op query, Op response) {
  if (auto r = Ready(); !r) return std::unexpected(r.error());
  // Stale replies of an earlier, timed-out query must not answer this one.
  if (auto r = port_.FlushInput(); !r) return std::unexpected(r.error());
  decoder_.DropPartial();
  if (auto r = Send(pelco_d::Extended(options_.address, query)); !r) return std::unexpected(r.error());
  int gap_ms = options_.idle_gap_ms > 0 ? options_.idle_gap_ms : std::max(2, 4 * 10000 / options_.serial.baud + 1);
  auto deadline = clock_->After(options_.reply_timeout_ms);
  auto last_byte = clock_->Now();
  uint8_t buf[64];
  for (;;) {
    while (auto f = decoder_.Next()) {
      const Frame& fr = f->frame;
      // Match by opcode: our own query echoed back is also a valid frame from this address.
      if (fr.address == options_.address && fr.cmd1 == 0 && fr.cmd2 == static_cast<uint8_t>(response)) return fr.Word();
    }
    auto n = port_.ReadSome(buf, deadline);
    if (!n) {
      if (n.error().code == Errc::kTimeout)
        return MakeError(Errc::kTimeout, Name() + ": no reply " + std::to_string(static_cast<int>(response)) + " within " +
                                             std::to_string(options_.reply_timeout_ms) + " ms");
      return std::unexpected(n.error());
    }
    auto now = clock_->Now();
    if (now - last_byte > std::chrono::milliseconds(gap_ms)) decoder_.DropPartial();
    last_byte = now;
    decoder_.Feed(std::span<const uint8_t>(buf, *n));
  }
}

Result<uint16_t> PelcoDDriver::Query(Op query, Op response) {
  if (!options_.expect_replies || !options_.model.reports_position)
    return MakeError(Errc::kNotSupported, Name() + " gives no replies (one-way link or model)");
  Result<uint16_t> r = MakeError(Errc::kTimeout, "no attempt");
  for (int attempt = 0; attempt <= options_.query_retries; ++attempt) {
    r = QueryOnce(query, response);
    if (r || (r.error().code != Errc::kTimeout && r.error().code != Errc::kGarbledReply)) return r;
  }
  return r;
}

Result<void> PelcoDDriver::MoveAbsolute(const AbsoluteMove& move) {
  if (!Finite(move.pan_deg) || !Finite(move.tilt_deg) || !Finite(move.zoom) || !Finite(move.zoom_raw))
    return MakeError(Errc::kInvalidArgument, "absolute move with a non-finite value");
  const auto& m = options_.model;
  if (move.pan_deg && !m.pan_deg.Contains(*move.pan_deg))
    return MakeError(Errc::kInvalidArgument, "pan " + std::to_string(*move.pan_deg) + " outside the model's range");
  if (move.tilt_deg && !m.tilt_deg.Contains(*move.tilt_deg))
    return MakeError(Errc::kInvalidArgument, "tilt " + std::to_string(*move.tilt_deg) + " outside the model's range");
  std::optional<uint16_t> zoom_word;
  if (move.zoom_raw) {
    if (*move.zoom_raw < 0 || *move.zoom_raw > m.zoom_tele_raw) return MakeError(Errc::kInvalidArgument, "raw zoom outside range");
    zoom_word = static_cast<uint16_t>(std::lround(*move.zoom_raw));
  } else if (move.zoom) {
    if (*move.zoom < 0 || *move.zoom > 1) return MakeError(Errc::kInvalidArgument, "zoom must be in [0, 1]");
    zoom_word = static_cast<uint16_t>(std::lround(*move.zoom * m.zoom_tele_raw));
  }
  std::lock_guard lock(mutex_);
  ArmDeadman(false);
  if (move.pan_deg) {
    if (auto r = Send(pelco_d::SetPanCentideg(options_.address, PanWord(m, *move.pan_deg))); !r) return r;
    commanded_.pan_deg = *move.pan_deg;
  }
  if (move.tilt_deg) {
    if (auto r = Send(pelco_d::SetTiltRaw(options_.address, TiltWord(m, *move.tilt_deg))); !r) return r;
    commanded_.tilt_deg = *move.tilt_deg;
  }
  if (zoom_word) {
    if (auto r = Send(pelco_d::SetZoomRaw(options_.address, *zoom_word)); !r) return r;
    commanded_.zoom_raw = *zoom_word;
    commanded_.zoom = m.zoom_tele_raw ? *zoom_word / static_cast<double>(m.zoom_tele_raw) : 0.0;
  }
  return {};
}

Result<void> PelcoDDriver::MoveRelative(const RelativeMove& move) {
  if (!std::isfinite(move.pan_deg) || !std::isfinite(move.tilt_deg) || !std::isfinite(move.zoom))
    return MakeError(Errc::kInvalidArgument, "relative move with a non-finite value");
  auto pos = Position();
  if (!pos) return std::unexpected(pos.error());
  AbsoluteMove a;
  if (move.pan_deg != 0) a.pan_deg = pos->pan_deg + move.pan_deg;
  if (move.tilt_deg != 0) a.tilt_deg = pos->tilt_deg + move.tilt_deg;
  if (move.zoom != 0) a.zoom = std::clamp(pos->zoom + move.zoom, 0.0, 1.0);
  a.speed = move.speed;
  return MoveAbsolute(a);
}

Result<void> PelcoDDriver::MoveContinuous(const ContinuousMove& move) {
  for (double s : {move.pan_speed, move.tilt_speed, move.zoom_speed})
    if (!std::isfinite(s) || s < -1.0 || s > 1.0) return MakeError(Errc::kInvalidArgument, "continuous speeds must be in [-1, 1]");
  pelco_d::Drive d;
  const auto& m = options_.model;
  d.pan = move.pan_speed > 0 ? m.pan_sign : (move.pan_speed < 0 ? -m.pan_sign : 0);
  d.tilt = move.tilt_speed > 0 ? 1 : (move.tilt_speed < 0 ? -1 : 0);
  d.zoom = move.zoom_speed > 0 ? 1 : (move.zoom_speed < 0 ? -1 : 0);
  d.pan_speed = SpeedCode(move.pan_speed);
  if (std::fabs(move.pan_speed) >= 1.0 && m.turbo_code) d.pan_speed = *m.turbo_code;
  d.tilt_speed = SpeedCode(move.tilt_speed);
  auto frame = pelco_d::EncodeDrive(options_.address, d, m.turbo_code);
  if (!frame) return std::unexpected(frame.error());
  std::lock_guard lock(mutex_);
  if (auto r = Send(*frame); !r) return r;
  ArmDeadman(d.pan != 0 || d.tilt != 0 || d.zoom != 0);
  return {};
}

Result<void> PelcoDDriver::Stop() {
  std::lock_guard lock(mutex_);
  ArmDeadman(false);
  return Send(pelco_d::Stop(options_.address));
}

Result<void> PelcoDDriver::Home() {
  AbsoluteMove a;
  a.pan_deg = std::clamp(0.0, options_.model.pan_deg.min, options_.model.pan_deg.max);
  a.tilt_deg = std::clamp(0.0, options_.model.tilt_deg.min, options_.model.tilt_deg.max);
  return MoveAbsolute(a);
}

Result<PtzPosition> PelcoDDriver::Position() {
  std::lock_guard lock(mutex_);
  if (!opened_) return MakeError(Errc::kNotOpen, Name() + " is not open");
  if (!options_.expect_replies || !options_.model.reports_position) return commanded_;
  const auto& m = options_.model;
  auto pan = Query(Op::kQueryPan, Op::kPanResponse);
  if (!pan) return std::unexpected(pan.error());
  auto tilt = Query(Op::kQueryTilt, Op::kTiltResponse);
  if (!tilt) return std::unexpected(tilt.error());
  auto zoom = Query(Op::kQueryZoom, Op::kZoomResponse);
  if (!zoom) return std::unexpected(zoom.error());
  PtzPosition p;
  p.pan_deg = PanDeg(m, *pan);
  p.tilt_deg = TiltDeg(m, *tilt);
  p.zoom_raw = *zoom;
  p.zoom = m.zoom_tele_raw ? std::min(1.0, *zoom / static_cast<double>(m.zoom_tele_raw)) : 0.0;
  return p;
}

Result<void> PelcoDDriver::WaitIdle(int timeout_ms) {
  if (timeout_ms < 0) return MakeError(Errc::kInvalidArgument, "negative timeout");
  auto deadline = clock_->After(timeout_ms);
  if (!options_.expect_replies || !options_.model.reports_position)
    return MakeError(Errc::kNotSupported, Name() + " cannot observe motion without replies");
  // Pelco-D has no motion status: idle = two position readings a poll interval apart agree.
  std::optional<PtzPosition> last;
  for (;;) {
    auto p = Position();
    if (!p && p.error().code != Errc::kTimeout) return std::unexpected(p.error());
    if (p && last && std::fabs(p->pan_deg - last->pan_deg) < 0.005 && std::fabs(p->tilt_deg - last->tilt_deg) < 0.005 &&
        p->zoom_raw == last->zoom_raw)
      return {};
    if (p) last = *p;
    if (clock_->After(options_.idle_poll_ms) > deadline)
      return MakeError(Errc::kTimeout, Name() + " still moving after " + std::to_string(timeout_ms) + " ms");
    clock_->SleepForMs(options_.idle_poll_ms);  // the poll period
  }
}

Result<void> PelcoDDriver::CheckPreset(int preset) const {
  const auto& wl = options_.model.preset_whitelist;
  if (std::find(wl.begin(), wl.end(), preset) == wl.end())
    return MakeError(Errc::kOutOfLimits, "preset " + std::to_string(preset) + " is not whitelisted for model " +
                                             options_.model.name + " (reserved presets trigger functions)");
  return {};
}

Result<void> PelcoDDriver::SetPreset(int preset) {
  if (auto r = CheckPreset(preset); !r) return r;
  auto f = pelco_d::SetPreset(options_.address, preset);
  if (!f) return std::unexpected(f.error());
  std::lock_guard lock(mutex_);
  return Send(*f);
}

Result<void> PelcoDDriver::GoToPreset(int preset) {
  if (auto r = CheckPreset(preset); !r) return r;
  auto f = pelco_d::GoToPreset(options_.address, preset);
  if (!f) return std::unexpected(f.error());
  std::lock_guard lock(mutex_);
  ArmDeadman(false);
  return Send(*f);
}

Result<void> PelcoDDriver::ClearPreset(int preset) {
  if (auto r = CheckPreset(preset); !r) return r;
  auto f = pelco_d::ClearPreset(options_.address, preset);
  if (!f) return std::unexpected(f.error());
  std::lock_guard lock(mutex_);
  return Send(*f);
}

Result<void> PelcoDDriver::SendRaw(Frame frame) {
  frame.address = options_.address;
  std::lock_guard lock(mutex_);
  return Send(frame);
}

void PelcoDDriver::ArmDeadman(bool moving) {
  // Called with mutex_ held.
  if (options_.deadman_ms <= 0) return;
  if (moving)
    deadman_deadline_ = std::chrono::steady_clock::now() + std::chrono::milliseconds(options_.deadman_ms);
  else
    deadman_deadline_.reset();
  deadman_cv_.notify_all();
}

void PelcoDDriver::DeadmanLoop() {
  std::unique_lock lock(mutex_);
  while (!deadman_quit_) {
    if (!deadman_deadline_) {
      deadman_cv_.wait(lock);
      continue;
    }
    auto deadline = *deadman_deadline_;
    if (deadman_cv_.wait_until(lock, deadline) == std::cv_status::timeout && deadman_deadline_ &&
        *deadman_deadline_ <= std::chrono::steady_clock::now()) {
      deadman_deadline_.reset();
      ++deadman_stops_;
      (void)Send(pelco_d::Stop(options_.address));  // best effort; the next call reports a lost port
    }
  }
}

}  // namespace ptzcal::drivers
