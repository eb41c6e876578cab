#include "daemon/ptzcald/job_head.h"

#include <algorithm>
#include <cmath>
#include <thread>

#include "calib/bundle/head_estimation.h"
#include "calib/imagecal/image_selfcal.h"

namespace ptzcal::daemon {

std::expected<JobHead, std::string> EstimateJobHead(const std::vector<JobSetting>& settings, calib::ImageSize size,
                                                    const RecalibrationSection& plan, double pan_sigma_deg,
                                                    double tilt_sigma_deg) {
  calib::RotatingBundleProblem job;
  job.image_size = size;
  int point_base = 0;
  for (size_t g = 0; g < settings.size(); ++g) {
    const JobSetting& s = settings[g];
    job.groups.push_back({s.calibration.intrinsics, s.calibration.distortion});
    const int frame_base = static_cast<int>(job.frames.size());
    for (size_t k = 0; k < s.reported.size(); ++k) {
      calib::BundleFrame f;
      f.id = "zoom" + std::to_string(g) + "-pose" + std::to_string(k);
      f.zoom_group = static_cast<int>(g);
      f.pan_deg = s.reported[k].first;
      f.tilt_deg = s.reported[k].second;
      job.frames.push_back(f);
    }
    int max_point = -1;
    for (const calib::BundleObservation& o : s.tracks) {
      job.observations.push_back({frame_base + o.frame, point_base + o.point, o.pixel});
      max_point = std::max(max_point, o.point);
    }
    point_base += max_point + 1;
  }
  if (job.observations.empty()) return std::unexpected(std::string("no tracks to estimate the head from"));
  calib::HeadEstimationOptions o;
  // The zoom chain ties each setting's principal point to the one before (the tele end, where the
  // rotations barely pin it, inherits the wide end's through the measured zoom centres).
  for (size_t g = 1; g < settings.size(); ++g)
    if (auto link = settings[g].link_from_previous) {
      link->from_group = static_cast<int>(g) - 1;
      link->to_group = static_cast<int>(g);
      o.bundle.principal_point_links.push_back(*link);
    }
  o.bundle.distortion_model = *calib::ParseDistortionModel(plan.distortion);
  o.bundle.square_pixels = true;
  o.bundle.zero_skew = true;
  o.bundle.loss = calib::BundleLoss::kHuber;
  o.bundle.loss_scale_px = 2.0;
  // The tracks are image measurements, as in the settings' own solves: their tolerances (a cost
  // change below 1e-10 of itself moves no parameter measurably) and every core.
  const calib::selfcal::Options image = calib::ImageSolveOptions();
  o.bundle.function_tolerance = image.function_tolerance;
  o.bundle.parameter_tolerance = image.parameter_tolerance;
  o.bundle.num_threads = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  o.head.initial.pan_scale = settings.front().calibration.pan_scale;
  o.head.initial.tilt_scale = settings.front().calibration.tilt_scale;
  o.head.pan_sigma_deg = pan_sigma_deg;
  o.head.tilt_sigma_deg = tilt_sigma_deg;
  auto r = calib::EstimateHead(job, o);
  if (!r) return std::unexpected("head estimate: " + r.error().message);
  JobHead out;
  out.head.geometry = r->head;
  out.head.uncertainty = r->uncertainty;
  out.pixel_noise_px = r->pixel_noise_px;
  for (size_t g = 0; g < settings.size(); ++g) {
    ZoomCalibration z = settings[g].calibration;
    z.intrinsics = r->bundle.intrinsics.at(g);
    z.distortion = r->bundle.distortion.at(g);
    if (g < r->bundle.stddev.size()) {
      const calib::IntrinsicsStddev& s = r->bundle.stddev[g];
      z.stddev = {s.fx.value_or(s.fy.value_or(0.0)), s.fy.value_or(s.fx.value_or(0.0)), s.skew.value_or(0.0),
                  s.cx.value_or(0.0), s.cy.value_or(0.0)};
    }
    z.pan_scale = r->head.pan_scale;
    z.tilt_scale = r->head.tilt_scale;
    out.zooms.push_back(z);
  }
  return out;
}

}  // namespace ptzcal::daemon
