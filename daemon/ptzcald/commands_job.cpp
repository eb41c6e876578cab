// The recalibration job's commands: recalibrate (start a job), cancel. A job runs on its own
// thread (recalibration_job.h) and hands its progress and its outcome back to the loop, which
// commits the result and tells the requester and the `progress` subscribers.
#include <algorithm>
#include <cmath>

#include "daemon/core/log.h"
#include "daemon/ptzcald/commands.h"
#include "daemon/ptzcald/metrics.h"

namespace ptzcal::daemon {
namespace {

PTZCAL_LOG_CATEGORY(kLog, "Server");

// The event to the requester and to every other `progress` subscriber.
void JobEvent(ServerState& s, int requester, std::string_view cls, const nlohmann::json& body) {
  const std::string line = EncodeEvent(cls, body);
  if (requester) s.out.Event(requester, line);
  s.out.Broadcast("progress", line, requester);
}

void FinishJob(ServerState& s, JobOutcome outcome) {
  if (!s.job) return;
  ServerState::Job& job = *s.job;
  ScopedLogContext log_context(job.id, "");
  if (job.thread.joinable()) job.thread.join();
  nlohmann::json ev{{"job", job.id}, {"state", ToString(outcome.state)}};
  if (!outcome.timing.empty()) ev["timing"] = outcome.timing;
  if (!outcome.head_error.empty()) ev["head_error"] = outcome.head_error;
  if (outcome.state == JobOutcome::State::kDone) {
    CalibrationRecord rec;
    if (s.store.current()) rec = *s.store.current();
    rec.job = job.id;
    rec.image_size = outcome.image_size;
    for (const ZoomCalibration& z : outcome.zooms) {
      std::erase_if(rec.zooms, [&](const ZoomCalibration& old) { return std::abs(old.zoom_raw - z.zoom_raw) < 0.5; });
      rec.zooms.push_back(z);
    }
    std::sort(rec.zooms.begin(), rec.zooms.end(),
              [](const ZoomCalibration& a, const ZoomCalibration& b) { return a.zoom_raw < b.zoom_raw; });
    // The head is the latest job's, estimated from its own frames; every setting's encoder scales
    // are the head's (docs/head.md).
    if (outcome.head) {
      rec.head = outcome.head;
      for (ZoomCalibration& z : rec.zooms) {
        z.pan_scale = outcome.head->geometry.pan_scale;
        z.tilt_scale = outcome.head->geometry.tilt_scale;
      }
    }
    auto committed = s.store.Commit(rec);
    if (!committed) {
      ev["state"] = "failed";
      ev["code"] = WireName(Errc::kInternal);
      ev["error"] = "could not commit: " + committed.error().message;
      PTZCAL_LOG(kLog, kError) << "job " << job.id << ": commit failed: " << committed.error().message;
    } else {
      ev["sequence"] = committed->sequence;
      s.out.Broadcast("calibration", EncodeEvent("CALIBRATION", ToJson(*committed)));
      PTZCAL_LOG(kLog, kNotice) << "job " << job.id << ": committed calibration " << committed->sequence;
    }
  } else {
    ev["code"] = WireName(outcome.error.code);
    ev["error"] = outcome.error.message;
    PTZCAL_LOG(kLog, kWarning) << "job " << job.id << " " << ToString(outcome.state) << ": " << outcome.error.message;
  }
  JobEvent(s, job.requester, "JOB", ev);
  DaemonMetricsRegistry().CountRecalibration(ev["state"].get<std::string>());
  s.last_job_result = ev;
  s.job.reset();
}

void Recalibrate(ServerState& s, const Call& call) {
  if (s.job) return s.Fail(call, Errc::kBusy, "job " + std::to_string(s.job->id) + " is running");
  const LimitsSection& limits = s.options.config.limits;
  std::vector<double> zooms = s.options.config.recalibration.zoom_settings;
  if (auto it = call.request.args.find("zooms"); it != call.request.args.end()) {
    if (!it->is_array() || it->empty())
      return s.Fail(call, Errc::kBadArgument, "argument 'zooms': expected a non-empty array of numbers in [0, 1]");
    zooms.clear();
    for (const auto& z : *it) {
      if (!z.is_number() || !std::isfinite(z.get<double>()) || z.get<double>() < limits.zoom_min ||
          z.get<double>() > limits.zoom_max)
        return s.Fail(call, Errc::kBadArgument, "argument 'zooms': each zoom must be a number within the zoom limits");
      zooms.push_back(z.get<double>());
    }
  }
  StartJob(s, std::move(zooms), call.client, call.request.id);
}

void Cancel(ServerState& s, const Call& call) {
  auto id = OptionalInteger(call.request.args, "job");
  if (!id) return s.Fail(call, id.error());
  if (!s.job || (*id && **id != s.job->id)) return s.Fail(call, Errc::kNotFound, "no such running job");
  s.job->cancel = true;
  s.Reply(call, {{"job", s.job->id}, {"cancelling", true}});
}

constexpr CommandEntry kJobCommands[] = {
    {"recalibrate", Recalibrate},
    {"cancel", Cancel},
};

}  // namespace

std::span<const CommandEntry> JobCommands() { return kJobCommands; }

void StartJob(ServerState& s, std::vector<double> zooms, int requester, const nlohmann::json& request_id) {
  s.job = std::make_unique<ServerState::Job>();
  ServerState::Job* job = s.job.get();
  job->id = s.next_job_id++;
  job->requester = requester;
  JobRequest req;
  req.id = job->id;
  req.zoom_settings = std::move(zooms);
  req.config = s.options.config;
  req.previous = s.store.current();
  if (requester) s.ReplyTo(requester, request_id, "recalibrate", {{"job", job->id}});
  JobEvent(s, requester, "JOB", {{"job", job->id}, {"state", "running"}});
  PTZCAL_LOG(kLog, kNotice) << "job " << job->id << ": recalibration started";
  job->thread = std::thread([&s, job, req] {
    // Every message of the job's thread carries its number (PTZCAL_JOB in the journal).
    ScopedLogContext log_context(job->id, "");
    auto emit = [&s, job](nlohmann::json p) {
      s.out.Post([&s, job, p] {
        if (s.job.get() != job) return;
        job->last_progress = p;
        JobEvent(s, job->requester, "PROGRESS", p);
      });
    };
    JobOutcome outcome = RunRecalibration(req, s.worker, s.solve, job->cancel, emit);
    s.out.Post([&s, outcome] { FinishJob(s, outcome); });
  });
}

}  // namespace ptzcal::daemon
