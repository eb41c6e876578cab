// Estimating the pan-tilt head's own geometry (calib/head/head_model.h: encoder scale per axis,
// tilt index error, collimation, trunnion, camera roll) jointly with every zoom setting's
// intrinsics and distortion, from a recalibration job's frames at all its settings: the rotating
// bundle (rotating_bundle.h) with BundleHeadOptions, solved twice so that the encoder priors are
// weighed against the reprojection noise measured on the data (the first solve measures it, the
// second uses it). Observability comes from the information matrix: a term the poses cannot pin is
// reported without a stddev and with the reason (docs/head.md, "Observability").
//
// Use (the daemon's recalibration job, one call per job):
//   RotatingBundleProblem job;            // every frame of every zoom setting of the job:
//     job.groups[g]       = the setting's lens, as calibrated per setting (the start);
//     job.frames[j]       = zoom_group, ref_from_cam (ignored), pan_deg and tilt_deg (both
//                           required: the head's reported angles for that frame);
//     job.observations    = matched points; points seen at several settings link them.
//   HeadEstimationOptions o;
//   o.bundle.distortion_model = ...; o.bundle.square_pixels = ...;   // as for the per-zoom solve
//   o.head.pan_sigma_deg = capabilities.pan_step_deg / sqrt(12);      // or the configured sigma
//   o.head.tilt_sigma_deg = ...;
//   auto r = EstimateHead(job, o);
//   r->head                 -> the record's "head" (true = scale x reported + offset);
//   r->uncertainty[i]       -> "stddev" of kHeadTermNames[i], or null with .reason;
//   r->bundle.intrinsics[g] -> the setting's intrinsics with the head in the model (and
//                              r->bundle.stddev[g], r->bundle.distortion[g]).
#pragma once

#include "calib/bundle/rotating_bundle.h"
#include "calib/head/head_model.h"

namespace ptzcal::calib {

struct HeadEstimationOptions {
  // Everything but `head` (set from `head` below); its rotation model, angle priors and encoder
  // correction must stay at their defaults.
  RotatingBundleOptions bundle;
  BundleHeadOptions head;  // prior_noise_px is the first solve's; the second measures it
};

struct HeadEstimate {
  HeadGeometry head;
  HeadUncertainty uncertainty;
  double pixel_noise_px = 0.0;  // reprojection noise per coordinate, as measured by the first solve
  RotatingBundleResult bundle;  // the second solve
};

// Errors: those of SolveRotatingBundle (a frame without reported angles is kInvalidArgument).
Result<HeadEstimate> EstimateHead(const RotatingBundleProblem& job, const HeadEstimationOptions& options);

}  // namespace ptzcal::calib
