// The head's commands: position, move (with "wait", polled until the head reports idle), stop.
// Every driver call runs on the device thread (ServerState::OnDevice); the answer comes back on
// the loop thread.
#include <algorithm>

#include "daemon/ptzcald/commands.h"
#include "daemon/ptzcald/errors.h"
#include "daemon/ptzcald/json_shapes.h"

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
  struct Moved {
    drivers::Result<void> result;
    std::optional<drivers::Frame> before;
    std::optional<drivers::PtzPosition> before_pos;
  };
  s.OnDevice(
      [rel, am, rm, monitor, grab_ms](Devices& d) {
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
        m.result = rel ? d.ptz->MoveRelative(rm) : d.ptz->MoveAbsolute(am);
        return m;
      },
      [&s, call, do_wait, monitor](Moved m) {
        const int settle_ms = s.options.config.recalibration.settle_timeout_ms;
        if (monitor) s.monitor_grab_pending = false;
        if (m.result && m.before && m.before_pos)
          s.monitor_watch = ServerState::MonitorWatch{std::move(*m.before), *m.before_pos, s.now_ms() + settle_ms, false};
        if (!m.result) return s.Fail(call, FromDriver(m.result.error()));
        if (do_wait) {
          s.move_waiters.push_back({s.next_move_waiter++, call.client, call.request.id, s.now_ms() + settle_ms, false});
        } else {
          s.Reply(call, {{"accepted", true}});
        }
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
};

}  // namespace

std::span<const CommandEntry> HeadCommands() { return kHeadCommands; }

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
          const nlohmann::json id = it->id;
          // Answered now: off the list first, since the answer may close the connection (and the
          // close forgets the client's waiters).
          s.move_waiters.erase(it);
          const drivers::Error* err = !r.idle ? &r.idle.error() : !*r.position ? &r.position->error() : nullptr;
          if (err) {
            s.FailTo(client, id, FromDriver(*err));
          } else {
            s.last_position = **r.position;
            s.ReplyTo(client, id, "move", {{"position", PositionJson(**r.position)}, {"settled", true}});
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
