// The head's commands: position, move (with "wait", polled until the head has settled), stop,
// and pointing with the committed calibration: center, project. Every move ends with an approach
// from below (head_motion.h). Every driver call runs on the device thread
// (ServerState::OnDevice); the answer comes back on the loop thread.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "daemon/ptzcald/commands.h"
#include "daemon/ptzcald/errors.h"
#include "daemon/ptzcald/head_motion.h"
#include "daemon/ptzcald/json_shapes.h"
#include "daemon/ptzcald/pointing.h"

namespace ptzcal::daemon {
namespace {

void Position(ServerState& s, const Call& call) {
  s.OnDevice([](Devices& d) { return d.ptz->Position(); },
             [&s, call](drivers::Result<drivers::PtzPosition> p) {
               if (!p) return s.Fail(call, FromDriver(p.error()));
               s.last_position = *p;
               s.Reply(call, PositionJson(*p));
             });
}

// The first failed argument of a set, if any.
template <typename... R>
const Error* FirstError(const R&... results) {
  const Error* e = nullptr;
  ((e = e ? e : (results ? nullptr : &results.error())), ...);
  return e;
}

void Move(ServerState& s, const Call& call) {
  if (s.job)
    return s.Fail(call, Errc::kBusy,
                  "recalibration job " + std::to_string(s.job->id) + " holds the head; cancel it first");
  const nlohmann::json& args = call.request.args;
  auto pan = OptionalNumber(args, "pan_deg");
  auto tilt = OptionalNumber(args, "tilt_deg");
  auto zoom = OptionalNumber(args, "zoom");
  auto zoom_raw = OptionalNumber(args, "zoom_raw");
  auto speed = OptionalNumber(args, "speed");
  auto relative = OptionalBool(args, "relative");
  auto wait = OptionalBool(args, "wait");
  if (const Error* e = FirstError(pan, tilt, zoom, zoom_raw, speed, relative, wait)) return s.Fail(call, *e);
  if (!*pan && !*tilt && !*zoom && !*zoom_raw)
    return s.Fail(call, Errc::kBadArgument, "move needs at least one of pan_deg, tilt_deg, zoom, zoom_raw");
  const double spd = speed->value_or(1.0);
  if (!(spd > 0.0 && spd <= 1.0)) return s.Fail(call, Errc::kBadArgument, "argument 'speed': must be in (0, 1]");
  const bool rel = relative->value_or(false);
  if (rel && zoom_raw->has_value())
    return s.Fail(call, Errc::kBadArgument, "argument 'zoom_raw': not allowed in a relative move");
  const bool do_wait = wait->value_or(false);
  drivers::AbsoluteMove am;
  drivers::RelativeMove rm;
  if (rel) {
    rm = {pan->value_or(0.0), tilt->value_or(0.0), zoom->value_or(0.0), spd};
  } else {
    am = {*pan, *tilt, *zoom, *zoom_raw, spd};
  }
  // Online monitoring needs the frame from before the move (and a calibration to compare with).
  const bool monitor = s.options.config.monitor.enabled && s.store.current() && !s.monitor_watch &&
                       !s.monitor_grab_pending && s.compute.pending() == 0;
  if (monitor) s.monitor_grab_pending = true;
  const int grab_ms = s.options.config.frames.grab_timeout_ms;
  const ApproachOptions approach = ApproachOptionsFrom(s.options.config.recalibration, s.options.config.limits);
  const int approach_timeout_ms = s.options.config.recalibration.settle_timeout_ms;
  struct Moved {
    drivers::Result<void> result;
    std::optional<drivers::Frame> before;
    std::optional<drivers::PtzPosition> before_pos;
  };
  s.OnDevice(
      [rel, am, rm, monitor, grab_ms, approach, approach_timeout_ms](Devices& d) {
        Moved m;
        if (monitor && d.frames) {
          auto p = d.ptz->Position();
          if (p && !p->moving) {
            if (auto f = d.frames->Grab(grab_ms)) {
              m.before = std::move(*f);
              m.before_pos = *p;
            }
          }
        }
        // A relative move is the absolute target it means, so that it too ends approached from
        // below (and the soft limits judge that target).
        drivers::AbsoluteMove target = am;
        if (rel) {
          auto p = d.ptz->Position();
          if (!p) {
            m.result = std::unexpected(p.error());
            return m;
          }
          target = {};
          target.speed = rm.speed;
          if (rm.pan_deg != 0.0) target.pan_deg = p->pan_deg + rm.pan_deg;
          if (rm.tilt_deg != 0.0) target.tilt_deg = p->tilt_deg + rm.tilt_deg;
          if (rm.zoom != 0.0) target.zoom = p->zoom + rm.zoom;
          if (!target.pan_deg && !target.tilt_deg && !target.zoom) {
            m.result = {};  // nothing to move
            return m;
          }
        }
        m.result = MoveApproachingFromBelow(*d.ptz, target, approach, approach_timeout_ms);
        return m;
      },
      [&s, call, do_wait, monitor](Moved m) {
        const int settle_ms = s.options.config.recalibration.settle_timeout_ms;
        if (monitor) s.monitor_grab_pending = false;
        if (m.result && m.before && m.before_pos)
          s.monitor_watch = ServerState::MonitorWatch{std::move(*m.before), *m.before_pos, s.now_ms() + settle_ms, false};
        if (!m.result) return s.Fail(call, FromDriver(m.result.error()));
        if (do_wait) {
          StartSettleWait(s, call, "move", nlohmann::json::object());
        } else {
          s.Reply(call, {{"accepted", true}});
        }
      });
}

// A required finite number.
Result<double> RequiredNumber(const nlohmann::json& args, const char* key) {
  auto v = OptionalNumber(args, key);
  if (!v) return std::unexpected(v.error());
  if (!*v) return MakeError(Errc::kBadArgument, std::string("argument '") + key + "': required");
  return **v;
}

void Center(ServerState& s, const Call& call) {
  if (s.job)
    return s.Fail(call, Errc::kBusy, "recalibration job " + std::to_string(s.job->id) + " holds the head; cancel it first");
  const nlohmann::json& args = call.request.args;
  auto u = RequiredNumber(args, "u");
  auto v = RequiredNumber(args, "v");
  auto wait = OptionalBool(args, "wait");
  if (const Error* e = FirstError(u, v, wait)) return s.Fail(call, *e);
  if (!s.store.current() || s.store.current()->zooms.empty())
    return s.Fail(call, Errc::kNoCalibration, "no calibration has been committed yet");
  const bool do_wait = wait->value_or(false);
  const Eigen::Vector2d pixel(*u, *v);
  // The current pose is read first (the pixel is of the view there), then the target planned on the
  // loop thread, then the move sent: the soft limits are checked before anything is sent.
  s.OnDevice([](Devices& d) { return d.ptz->Position(); }, [&s, call, pixel, do_wait](drivers::Result<drivers::PtzPosition> p) {
    if (!p) return s.Fail(call, FromDriver(p.error()));
    s.last_position = *p;
    if (p->moving) return s.Fail(call, Errc::kBusy, "the head is moving: center needs a settled view");
    if (s.job) return s.Fail(call, Errc::kBusy, "recalibration job " + std::to_string(s.job->id) + " holds the head");
    if (!s.store.current()) return s.Fail(call, Errc::kNoCalibration, "no calibration has been committed yet");
    auto model = PointingModelAt(*s.store.current(), p->zoom_raw);
    if (!model) return s.Fail(call, Errc::kInternal, model.error());
    const double pan_step = s.capabilities ? s.capabilities->pan_step_deg : 0.0;
    const double tilt_step = s.capabilities ? s.capabilities->tilt_step_deg : 0.0;
    auto plan = PlanCenter(*model, *p, pixel, pan_step, tilt_step);
    if (!plan) {
      if (plan.error().first == CenterError::kPixelOutsideFrame) return s.Fail(call, Errc::kBadArgument, plan.error().second);
      return s.Fail(call, Errc::kOutOfLimits, "no reachable pose centres that pixel (" + plan.error().second + "); nothing sent");
    }
    const Config& cfg = s.options.config;
    const ApproachOptions approach = ApproachOptionsFrom(cfg.recalibration, cfg.limits);
    const double pan = plan->target.pan_deg, tilt = plan->target.tilt_deg;
    if (!approach.pan_limits_deg.Contains(pan) || !approach.tilt_limits_deg.Contains(tilt)) {
      char buf[200];
      std::snprintf(buf, sizeof buf, "target pan %.3f, tilt %.3f is outside the soft limits; nothing sent", pan, tilt);
      return s.Fail(call, Errc::kOutOfLimits, buf);
    }
    nlohmann::json body{{"target", {{"pan_deg", pan}, {"tilt_deg", tilt}}},
                        {"predicted_residual_px", plan->predicted_residual_px}};
    drivers::AbsoluteMove m;
    m.pan_deg = pan;
    m.tilt_deg = tilt;
    const int timeout_ms = cfg.recalibration.settle_timeout_ms;
    s.OnDevice([m, approach, timeout_ms](Devices& d) { return MoveApproachingFromBelow(*d.ptz, m, approach, timeout_ms); },
               [&s, call, body, do_wait](drivers::Result<void> r) {
                 if (!r) return s.Fail(call, FromDriver(r.error()));
                 if (!do_wait) return s.Reply(call, body);
                 StartSettleWait(s, call, "center", body);
               });
  });
}

void Project(ServerState& s, const Call& call) {
  const nlohmann::json& args = call.request.args;
  auto pan = RequiredNumber(args, "pan_deg");
  auto tilt = RequiredNumber(args, "tilt_deg");
  if (const Error* e = FirstError(pan, tilt)) return s.Fail(call, *e);
  if (!s.store.current() || s.store.current()->zooms.empty())
    return s.Fail(call, Errc::kNoCalibration, "no calibration has been committed yet");
  const calib::ReportedPose other{*pan, *tilt};
  s.OnDevice([](Devices& d) { return d.ptz->Position(); }, [&s, call, other](drivers::Result<drivers::PtzPosition> p) {
    if (!p) return s.Fail(call, FromDriver(p.error()));
    s.last_position = *p;
    if (!s.store.current()) return s.Fail(call, Errc::kNoCalibration, "no calibration has been committed yet");
    auto model = PointingModelAt(*s.store.current(), p->zoom_raw);
    if (!model) return s.Fail(call, Errc::kInternal, model.error());
    auto px = ProjectPose(*model, *p, other);
    if (!px) return s.Reply(call, {{"pixel", nullptr}});
    s.Reply(call, {{"pixel", {{"u", px->x()}, {"v", px->y()}}}});
  });
}

void Stop(ServerState& s, const Call& call) {
  if (s.job) s.job->cancel = true;
  s.OnDevice([](Devices& d) { return d.ptz->Stop(); },
             [&s, call](drivers::Result<void> r) {
               if (!r) return s.Fail(call, FromDriver(r.error()));
               s.Reply(call, {{"stopped", true}});
             });
}

constexpr CommandEntry kHeadCommands[] = {
    {"position", Position},
    {"move", Move},
    {"stop", Stop},
    {"center", Center},
    {"project", Project},
};

}  // namespace

std::span<const CommandEntry> HeadCommands() { return kHeadCommands; }

void StartSettleWait(ServerState& s, const Call& call, std::string command, nlohmann::json body) {
  const RecalibrationSection& r = s.options.config.recalibration;
  ServerState::MoveWaiter w;
  w.serial = s.next_move_waiter++;
  w.client = call.client;
  w.id = call.request.id;
  w.deadline_ms = s.now_ms() + r.settle_timeout_ms;
  w.command = std::move(command);
  w.body = std::move(body);
  w.settle = std::make_shared<SettleTracker>(r.settle_interval_ms, s.capabilities ? s.capabilities->pan_step_deg : 0.0,
                                             s.capabilities ? s.capabilities->tilt_step_deg : 0.0);
  s.move_waiters.push_back(std::move(w));
}

void PollMoveWaiters(ServerState& s) {
  const int64_t now = s.now_ms();
  // The late ones first, off the list before they are answered (an answer may close a connection,
  // and the close forgets that client's waiters).
  std::vector<ServerState::MoveWaiter> late;
  std::erase_if(s.move_waiters, [&](const ServerState::MoveWaiter& w) {
    if (w.query_pending || now <= w.deadline_ms) return false;
    late.push_back(w);
    return true;
  });
  for (const ServerState::MoveWaiter& w : late) s.FailTo(w.client, w.id, {Errc::kDevice, "the head did not settle in time"});
  for (ServerState::MoveWaiter& w : s.move_waiters) {
    if (w.query_pending) continue;
    w.query_pending = true;
    const int client = w.client;
    const int64_t serial = w.serial;
    // The driver's own idle test (completions, status polling), in short slices so that other
    // requests interleave on the device thread.
    struct Idle {
      drivers::Result<void> idle;
      std::optional<drivers::Result<drivers::PtzPosition>> position;
    };
    s.OnDevice(
        [](Devices& d) {
          Idle r{d.ptz->WaitIdle(50), std::nullopt};
          if (r.idle) r.position = d.ptz->Position();
          return r;
        },
        [&s, client, serial](Idle r) {
          auto it = std::find_if(s.move_waiters.begin(), s.move_waiters.end(),
                                 [serial](const ServerState::MoveWaiter& m) { return m.serial == serial; });
          if (it == s.move_waiters.end()) return;
          it->query_pending = false;
          if (!r.idle && r.idle.error().code == drivers::Errc::kTimeout) return;  // still moving
          // Idle: the reported position must also hold still for the settle interval.
          if (r.idle && *r.position && it->settle) {
            it->settle->Update(**r.position, s.now_ms());
            if (!it->settle->Settled()) return;
          }
          const nlohmann::json id = it->id;
          const std::string command = it->command;
          nlohmann::json body = it->body;
          // Answered now: off the list first, since the answer may close the connection (and the
          // close forgets the client's waiters).
          s.move_waiters.erase(it);
          const drivers::Error* err = !r.idle ? &r.idle.error() : !*r.position ? &r.position->error() : nullptr;
          if (err) {
            s.FailTo(client, id, FromDriver(*err));
          } else {
            s.last_position = **r.position;
            body["position"] = PositionJson(**r.position);
            body["settled"] = true;
            s.ReplyTo(client, id, command, body);
          }
        });
  }
}

void PublishPosition(ServerState& s) {
  const int64_t now = s.now_ms();
  if (!s.out.AnySubscriber("position") || s.position_query_pending || now - s.last_position_query_ms < 200) return;
  s.last_position_query_ms = now;
  s.position_query_pending = true;
  s.OnDevice([](Devices& d) { return d.ptz->Position(); },
             [&s](drivers::Result<drivers::PtzPosition> p) {
               s.position_query_pending = false;
               if (!p) return;
               s.last_position = *p;
               nlohmann::json j = PositionJson(*p);
               if (j != s.last_published_position) {
                 s.last_published_position = j;
                 s.out.Broadcast("position", EncodeEvent("POSITION", j));
               }
             });
}

}  // namespace ptzcal::daemon
