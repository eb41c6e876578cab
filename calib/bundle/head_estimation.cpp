#include "calib/bundle/head_estimation.h"

#include <algorithm>
#include <cmath>

namespace ptzcal::calib {

Result<HeadEstimate> EstimateHead(const RotatingBundleProblem& job, const HeadEstimationOptions& options) {
  RotatingBundleOptions o = options.bundle;
  o.head = options.head;
  o.compute_uncertainty = false;
  auto first = SolveRotatingBundle(job, o);
  if (!first) return std::unexpected(first.error());
  // The reprojection noise: the RMS per coordinate, corrected for the parameters the fit absorbed
  // (all of them counted against the reprojection residuals, which hold nearly all the data).
  const int m = static_cast<int>(2 * job.observations.size());
  const int dof = std::max(1, m - first->num_free_params);
  const double noise = std::max(1e-6, first->rms_px * std::sqrt(static_cast<double>(m) / dof));

  // Second solve from the first one's solution, the priors weighed by the measured noise.
  RotatingBundleProblem second_job = job;
  for (size_t g = 0; g < job.groups.size(); ++g) {
    second_job.groups[g].intrinsics = first->intrinsics[g];
    second_job.groups[g].distortion = first->distortion[g];
  }
  second_job.initial_rays = first->rays;
  o = options.bundle;
  o.head = options.head;
  o.head->initial = *first->head;
  o.head->prior_noise_px = noise;
  o.principal_point_prior_noise_px = noise;  // the principal point priors and links likewise
  auto second = SolveRotatingBundle(second_job, o);
  if (!second) return std::unexpected(second.error());
  HeadEstimate e;
  e.head = *second->head;
  e.uncertainty = second->head_uncertainty;
  e.pixel_noise_px = noise;
  e.bundle = std::move(*second);
  return e;
}

}  // namespace ptzcal::calib
