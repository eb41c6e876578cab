// The rotating-camera bundle on synthetic scenes: exact recovery without noise (both rotation
// models, every distortion model, pan and tilt up to +-40 deg, from perturbed starts), hardware
// angle priors with an encoder scale, outvoted priors, unobservable parameters, and bad input.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "calib/bundle/bundle_scenes.h"
#include "calib/bundle/rotating_bundle.h"

namespace ptzcal::calib {
namespace {

using ::testing::Contains;
using ::testing::Not;

double RelErr(double a, double b) { return std::abs(a - b) / std::max(std::abs(b), 1e-300); }

double AngleBetween(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle();
}

Distortion TrueDistortion(DistortionModel m, double r2) {
  Distortion d;
  d.model = m;
  switch (m) {
    case DistortionModel::kNone: break;
    case DistortionModel::kPoly: d.coeffs = {-0.18, 0.05, 0.0}; break;
    case DistortionModel::kAnalytic: d.coeffs = {-0.07, -0.04, 0.0}; break;
    case DistortionModel::kPiecewise:
      d.coeffs = {0.985, -0.06, 0.955};
      d.r2 = r2;
      break;
  }
  return d;
}

// Largest undistorted normalised radius of an image with these intrinsics (its corners).
double CornerRadius(const Intrinsics& k, const ImageSize& size) {
  const Eigen::Matrix3d k_inv = k.K().inverse();
  double r = 0.0;
  for (double u : {0.0, 1.0 * size.width}) {
    for (double v : {0.0, 1.0 * size.height}) {
      const Eigen::Vector3d x = k_inv * Eigen::Vector3d(u, v, 1.0);
      r = std::max(r, x.head<2>().norm());
    }
  }
  return r;
}

// Moves every initial value off the truth: intrinsics by a few percent, rotations by ~0.5 deg,
// distortion to the identity, rays re-seeded from the observations by the solver.
void Perturb(RotatingBundleProblem* p, uint64_t seed, bool keep_reference = true) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (auto& g : p->groups) {
    g.intrinsics.fx *= 1.0 + 0.03 * u(rng);
    g.intrinsics.fy *= 1.0 + 0.03 * u(rng);
    g.intrinsics.skew = 0.0;
    g.intrinsics.cx += 6.0 * u(rng);
    g.intrinsics.cy += 6.0 * u(rng);
    const double r2 = g.distortion.r2;
    g.distortion = Distortion::Identity(g.distortion.model, r2);
  }
  for (size_t f = 0; f < p->frames.size(); ++f) {
    if (keep_reference && static_cast<int>(f) == p->reference_frame) continue;
    const Eigen::Vector3d w(u(rng), u(rng), 0.3 * u(rng));
    p->frames[f].ref_from_cam =
        p->frames[f].ref_from_cam * Eigen::AngleAxisd(DegToRad(0.5), w.normalized()).toRotationMatrix();
  }
  p->initial_rays.clear();
}

struct GridCase {
  DistortionModel model;
};

class BundleNoiseFree : public ::testing::TestWithParam<DistortionModel> {};

// Pan and tilt in {-40, -20, 0, 20, 40} deg (the physical composition), full K with skew, the
// distortion model under test: every parameter to 1e-8 relative.
TEST_P(BundleNoiseFree, PanTiltHeadRecoversEverythingAtFortyDegrees) {
  const ImageSize size{640, 480};
  const Intrinsics k{800.0, 812.0, 0.7, 331.0, 236.0};
  const DistortionModel model = GetParam();
  const Distortion truth_d = TrueDistortion(model, CornerRadius(k, size));
  const std::vector<double> angles{-40.0, -20.0, 0.0, 20.0, 40.0};
  const BundleScene scene = MakePanTiltGridScene(size, {k, truth_d}, angles, angles, 30, 7);
  RotatingBundleProblem p = MakeBundleProblem(scene, 0.0, 1);
  p.reference_frame = 12;  // pan 0, tilt 0
  ASSERT_TRUE(p.frames[12].ref_from_cam.isIdentity(1e-15));
  Perturb(&p, 11);
  RotatingBundleOptions o;
  o.rotation_model = BundleRotationModel::kPanTilt;
  o.distortion_model = model;
  o.max_iterations = 200;
  const auto res = SolveRotatingBundle(p, o);
  ASSERT_TRUE(res.has_value()) << res.error().ToString();
  const Intrinsics& e = res->intrinsics[0];
  EXPECT_LT(RelErr(e.fx, k.fx), 1e-8);
  EXPECT_LT(RelErr(e.fy, k.fy), 1e-8);
  EXPECT_LT(RelErr(e.skew, k.skew), 1e-8);
  EXPECT_LT(RelErr(e.cx, k.cx), 1e-8);
  EXPECT_LT(RelErr(e.cy, k.cy), 1e-8);
  for (int i = 0; i < NumDistortionCoeffs(model); ++i) {
    EXPECT_LT(RelErr(res->distortion[0].coeffs[i], truth_d.coeffs[i]), 1e-8) << "coefficient " << i;
  }
  for (size_t f = 0; f < p.frames.size(); ++f) {
    EXPECT_LT(AngleBetween(res->frames[f].ref_from_cam, scene.ref_from_cam[f]), 1e-9) << "frame " << f;
  }
  EXPECT_LT(res->rms_px, 1e-7);
  EXPECT_TRUE(res->unobservable.empty());
  EXPECT_LT(res->final_cost, 1e-3 * res->initial_cost);
}

// The general (quaternion) model on Hartley's 10-view cone with random roll, with distortion.
TEST_P(BundleNoiseFree, GeneralRotationRecoversEverything) {
  const DistortionModel model = GetParam();
  BundleScene scene = MakeHartleyConeScene(10, 30.0, 150, 3);
  const Intrinsics k = scene.groups[0].intrinsics;
  scene.groups[0].distortion = TrueDistortion(model, CornerRadius(k, scene.image_size));
  // Re-observe through the distorted camera.
  BundleScene distorted = scene;
  distorted.observations.clear();
  for (const auto& ob : scene.observations) {
    Eigen::Vector2d px;
    ASSERT_TRUE(ProjectSceneRay(k, scene.groups[0].distortion, scene.ref_from_cam[ob.frame], scene.rays[ob.point], &px));
    distorted.observations.push_back({ob.frame, ob.point, px});
  }
  RotatingBundleProblem p = MakeBundleProblem(distorted, 0.0, 1);
  Perturb(&p, 5);
  RotatingBundleOptions o;
  o.rotation_model = BundleRotationModel::kGeneral;
  o.distortion_model = model;
  o.max_iterations = 200;
  const auto res = SolveRotatingBundle(p, o);
  ASSERT_TRUE(res.has_value()) << res.error().ToString();
  const Intrinsics& e = res->intrinsics[0];
  EXPECT_LT(RelErr(e.fx, k.fx), 1e-8);
  EXPECT_LT(RelErr(e.fy, k.fy), 1e-8);
  EXPECT_LT(std::abs(e.skew - k.skew), 1e-8 * k.fx);  // true skew is 0: relative to the scale of K
  EXPECT_LT(RelErr(e.cx, k.cx), 1e-8);
  EXPECT_LT(RelErr(e.cy, k.cy), 1e-8);
  for (int i = 0; i < NumDistortionCoeffs(model); ++i) {
    EXPECT_LT(RelErr(res->distortion[0].coeffs[i], scene.groups[0].distortion.coeffs[i]), 1e-8) << i;
  }
  for (size_t f = 0; f < p.frames.size(); ++f) {
    EXPECT_LT(AngleBetween(res->frames[f].ref_from_cam, scene.ref_from_cam[f]), 1e-9) << "frame " << f;
  }
}

INSTANTIATE_TEST_SUITE_P(EveryModel, BundleNoiseFree,
                         ::testing::Values(DistortionModel::kNone, DistortionModel::kPoly,
                                           DistortionModel::kAnalytic, DistortionModel::kPiecewise),
                         [](const auto& info) { return std::string(ToString(info.param)); });

// Two zoom settings with a shared principal point and square pixels.
TEST(BundleNoiseFreeZoom, TwoZoomGroupsSharedPrincipalPoint) {
  const ImageSize size{640, 480};
  const std::vector<double> pans{-20.0, 0.0, 20.0};
  const std::vector<double> tilts{-10.0, 0.0, 10.0};
  const Intrinsics k0{700.0, 700.0, 0.0, 325.0, 238.0};
  const Intrinsics k1{1100.0, 1100.0, 0.0, 325.0, 238.0};
  BundleScene a = MakePanTiltGridScene(size, {k0, {}}, pans, tilts, 40, 1);
  BundleScene b = MakePanTiltGridScene(size, {k1, {}}, pans, tilts, 40, 2);
  // Merge: frames of b use zoom group 1 and see both ray sets.
  BundleScene s = a;
  s.groups.push_back(b.groups[0]);
  for (const auto& r : b.ref_from_cam) s.ref_from_cam.push_back(r);
  for (size_t i = 0; i < b.ref_from_cam.size(); ++i) s.zoom_group.push_back(1);
  s.rays.insert(s.rays.end(), b.rays.begin(), b.rays.end());
  s.observations.clear();
  for (size_t f = 0; f < s.ref_from_cam.size(); ++f) {
    const Intrinsics& k = s.groups[s.zoom_group[f]].intrinsics;
    for (size_t i = 0; i < s.rays.size(); ++i) {
      Eigen::Vector2d px;
      if (ProjectSceneRay(k, {}, s.ref_from_cam[f], s.rays[i], &px) && px.x() >= 0 && px.x() < 640 &&
          px.y() >= 0 && px.y() < 480) {
        s.observations.push_back({static_cast<int>(f), static_cast<int>(i), px});
      }
    }
  }
  RotatingBundleProblem p = MakeBundleProblem(s, 0.0, 1);
  p.reference_frame = 4;
  Perturb(&p, 3);
  RotatingBundleOptions o;
  o.rotation_model = BundleRotationModel::kPanTilt;
  o.square_pixels = true;
  o.zero_skew = true;
  o.shared.cx = o.shared.cy = true;
  const auto res = SolveRotatingBundle(p, o);
  ASSERT_TRUE(res.has_value()) << res.error().ToString();
  EXPECT_LT(RelErr(res->intrinsics[0].fx, 700.0), 1e-8);
  EXPECT_LT(RelErr(res->intrinsics[1].fx, 1100.0), 1e-8);
  EXPECT_EQ(res->intrinsics[0].fy, res->intrinsics[0].fx);
  EXPECT_EQ(res->intrinsics[0].cx, res->intrinsics[1].cx);
  EXPECT_LT(RelErr(res->intrinsics[1].cx, 325.0), 1e-8);
  EXPECT_LT(RelErr(res->intrinsics[1].cy, 238.0), 1e-8);
  EXPECT_EQ(res->intrinsics[1].skew, 0.0);
  // Free: fx per group, the shared cx, cy; fy and skew are tied, so no deviation is reported.
  EXPECT_TRUE(res->stddev[0].fx.has_value());
  EXPECT_TRUE(res->stddev[1].cx.has_value());
  EXPECT_FALSE(res->stddev[0].fy.has_value());
  EXPECT_FALSE(res->stddev[0].skew.has_value());
}

// A wide group that rotates, and a tele group seen from one pose only (the reference's): nothing
// but the zoom link ties the tele group's principal point, which moved with zoom, to the image.
struct ZoomLinkScene {
  RotatingBundleProblem problem;
  Intrinsics wide{700.0, 700.0, 0.0, 322.0, 238.0};
  Intrinsics tele{2100.0, 2100.0, 0.0, 329.0, 233.0};
  PrincipalPointLink link;
};

ZoomLinkScene MakeZoomLinkScene() {
  ZoomLinkScene z;
  const ImageSize size{640, 480};
  BundleScene s = MakePanTiltGridScene(size, {z.wide, {}}, {-20.0, 0.0, 20.0}, {-10.0, 0.0, 10.0}, 60, 5);
  s.groups.push_back({z.tele, {}});
  const int tele_frame = static_cast<int>(s.ref_from_cam.size());
  s.ref_from_cam.push_back(s.ref_from_cam[4]);  // pan 0, tilt 0: the head still, zoomed
  s.zoom_group.push_back(1);
  for (size_t i = 0; i < s.rays.size(); ++i) {
    Eigen::Vector2d px;
    if (ProjectSceneRay(z.tele, {}, s.ref_from_cam[tele_frame], s.rays[i], &px) && px.x() >= 0 && px.x() < 640 &&
        px.y() >= 0 && px.y() < 480)
      s.observations.push_back({tele_frame, static_cast<int>(i), px});
  }
  z.problem = MakeBundleProblem(s, 0.0, 1);
  z.problem.reference_frame = 4;
  // The pure-zoom map x -> c1 + s (x - c0) and its fixed point, from the truth.
  const double ratio = z.tele.fx / z.wide.fx;
  const Eigen::Vector2d c0(z.wide.cx, z.wide.cy), c1(z.tele.cx, z.tele.cy);
  z.link.from_group = 0;
  z.link.to_group = 1;
  z.link.zoom_centre_px = (c1 - ratio * c0) / (1.0 - ratio);
  z.link.sigma_px = {0.05, 0.05};
  return z;
}

TEST(BundleZoomLink, CarriesThePrincipalPointToAGroupThatCannotPinIt) {
  ZoomLinkScene z = MakeZoomLinkScene();
  Perturb(&z.problem, 11);
  RotatingBundleOptions o;
  o.rotation_model = BundleRotationModel::kPanTilt;
  o.square_pixels = true;
  o.zero_skew = true;
  o.principal_point_links = {z.link};
  const auto res = SolveRotatingBundle(z.problem, o);
  ASSERT_TRUE(res.has_value()) << res.error().ToString();
  EXPECT_NEAR(res->intrinsics[0].cx, z.wide.cx, 1e-6);
  EXPECT_NEAR(res->intrinsics[1].fx, z.tele.fx, 1e-6 * z.tele.fx);
  EXPECT_NEAR(res->intrinsics[1].cx, z.tele.cx, 1e-6);
  EXPECT_NEAR(res->intrinsics[1].cy, z.tele.cy, 1e-6);
  EXPECT_THAT(res->unobservable, Not(Contains("principal_point")));


  // The link, not the tele frame's own perspective, holds it: a zoom centre 1 px off in x moves
  // the tele principal point by (1 - s) px, s = 3 (the wide one, pinned by its rotations, stays).
  o.principal_point_links[0].zoom_centre_px.x() += 1.0;
  const auto moved = SolveRotatingBundle(z.problem, o);
  ASSERT_TRUE(moved.has_value()) << moved.error().ToString();
  EXPECT_NEAR(moved->intrinsics[0].cx, z.wide.cx, 0.05);
  EXPECT_NEAR(moved->intrinsics[1].cx, z.tele.cx - 2.0, 0.2);
  EXPECT_NEAR(moved->intrinsics[1].cy, z.tele.cy, 0.2);
}

TEST(BundleZoomLink, BadLinksAreRefused) {
  ZoomLinkScene z = MakeZoomLinkScene();
  RotatingBundleOptions o;
  o.rotation_model = BundleRotationModel::kPanTilt;
  o.square_pixels = true;
  o.zero_skew = true;
  PrincipalPointLink bad = z.link;
  bad.to_group = 2;
  o.principal_point_links = {bad};
  EXPECT_EQ(SolveRotatingBundle(z.problem, o).error().code, Errc::kInvalidArgument);
  bad = z.link;
  bad.sigma_px = {0.0, 1.0};
  o.principal_point_links = {bad};
  EXPECT_EQ(SolveRotatingBundle(z.problem, o).error().code, Errc::kInvalidArgument);
  o.principal_point_links = {z.link};
  o.shared.cx = o.shared.cy = true;
  EXPECT_EQ(SolveRotatingBundle(z.problem, o).error().code, Errc::kInvalidArgument);
}

// ---- Priors and the encoder -------------------------------------------------------------------

struct PriorScene {
  BundleScene scene;
  RotatingBundleProblem problem;
};

// A head whose pan encoder reads 1/1.08 of the true angle and whose tilt reads 1.5 deg high; the
// initial orientations are the raw hardware angles.
PriorScene MiscalibratedHead(double noise_px, uint64_t seed) {
  const ImageSize size{640, 480};
  const Intrinsics k{900.0, 900.0, 0.0, 322.0, 243.0};
  const std::vector<double> pans{-30.0, -15.0, 0.0, 15.0, 30.0};
  const std::vector<double> tilts{-10.0, 0.0, 10.0};
  PriorScene ps;
  ps.scene = MakePanTiltGridScene(size, {k, {}}, pans, tilts, 40, seed);
  ps.problem = MakeBundleProblem(ps.scene, noise_px, seed + 1);
  ps.problem.reference_frame = 7;  // pan 0, tilt 0
  for (size_t f = 0; f < ps.problem.frames.size(); ++f) {
    const PanTiltRoll a = PanTiltRollFromOrientation(ps.scene.ref_from_cam[f]);
    auto& fr = ps.problem.frames[f];
    fr.pan_deg = a.pan_deg / 1.08;
    fr.tilt_deg = a.tilt_deg + 1.5;
    if (static_cast<int>(f) != ps.problem.reference_frame) {
      fr.ref_from_cam = OrientationFromPanTiltRoll(DegToRad(*fr.pan_deg), DegToRad(*fr.tilt_deg), 0.0);
    }
  }
  ps.problem.groups[0].intrinsics.fx = ps.problem.groups[0].intrinsics.fy = 950.0;
  ps.problem.initial_rays.clear();
  return ps;
}

TEST(BundlePriors, EncoderScaleAndOffsetRecoveredNoiseFree) {
  PriorScene ps = MiscalibratedHead(0.0, 21);
  RotatingBundleOptions o;
  o.rotation_model = BundleRotationModel::kPanTilt;
  o.square_pixels = o.zero_skew = true;
  o.prior_sigma_deg = 0.2;
  o.estimate_pan_scale = true;
  o.estimate_tilt_offset = true;
  const auto res = SolveRotatingBundle(ps.problem, o);
  ASSERT_TRUE(res.has_value()) << res.error().ToString();
  EXPECT_NEAR(res->encoder.pan_scale, 1.08, 1e-8);
  EXPECT_NEAR(res->encoder.tilt_offset_deg, -1.5, 1e-7);
  EXPECT_EQ(res->encoder.pan_offset_deg, 0.0);
  EXPECT_EQ(res->encoder.tilt_scale, 1.0);
  EXPECT_LT(RelErr(res->intrinsics[0].fx, 900.0), 1e-8);
  EXPECT_FALSE(res->priors_outvoted);
  for (const auto& fr : res->frames) {
    ASSERT_TRUE(fr.pan_prior_residual_deg.has_value());
    EXPECT_LT(std::abs(*fr.pan_prior_residual_deg), 1e-6);
  }
}

TEST(BundlePriors, EncoderScaleRecoveredWithNoise) {
  PriorScene ps = MiscalibratedHead(0.5, 31);
  RotatingBundleOptions o;
  o.rotation_model = BundleRotationModel::kPanTilt;
  o.square_pixels = o.zero_skew = true;
  o.prior_sigma_deg = 0.2;
  o.estimate_pan_scale = true;
  o.estimate_tilt_offset = true;
  const auto res = SolveRotatingBundle(ps.problem, o);
  ASSERT_TRUE(res.has_value()) << res.error().ToString();
  // 0.5 px on ~600 observations: the pan angles are known to ~0.005 deg, so the 8% scale to ~1e-3.
  EXPECT_NEAR(res->encoder.pan_scale, 1.08, 2e-3);
  EXPECT_NEAR(res->encoder.tilt_offset_deg, -1.5, 0.05);
  EXPECT_LT(RelErr(res->intrinsics[0].fx, 900.0), 5e-3);
  EXPECT_FALSE(res->priors_outvoted);
}

// Without the encoder model the same head's priors disagree by up to 2.2 deg with the images.
TEST(BundlePriors, MiscalibratedEncoderWithoutScaleIsOutvoted) {
  PriorScene ps = MiscalibratedHead(0.5, 41);
  RotatingBundleOptions o;
  o.rotation_model = BundleRotationModel::kPanTilt;
  o.square_pixels = o.zero_skew = true;
  o.prior_sigma_deg = 0.2;
  const auto res = SolveRotatingBundle(ps.problem, o);
  ASSERT_TRUE(res.has_value()) << res.error().ToString();
  EXPECT_TRUE(res->priors_outvoted);
  // The images win: the focal length is still right.
  EXPECT_LT(RelErr(res->intrinsics[0].fx, 900.0), 1e-2);
}

TEST(BundlePriors, GrosslyWrongAngleOfOneFrameDetected) {
  for (auto model : {BundleRotationModel::kPanTilt, BundleRotationModel::kGeneral}) {
    PriorScene ps = MiscalibratedHead(0.3, 51);
    for (size_t f = 0; f < ps.problem.frames.size(); ++f) {  // correct priors everywhere...
      const PanTiltRoll a = PanTiltRollFromOrientation(ps.scene.ref_from_cam[f]);
      ps.problem.frames[f].pan_deg = a.pan_deg;
      ps.problem.frames[f].tilt_deg = a.tilt_deg;
      ps.problem.frames[f].ref_from_cam = ps.scene.ref_from_cam[f];
    }
    RotatingBundleOptions o;
    o.rotation_model = model;
    o.square_pixels = o.zero_skew = true;
    o.prior_sigma_deg = 0.5;
    const auto good = SolveRotatingBundle(ps.problem, o);
    ASSERT_TRUE(good.has_value()) << good.error().ToString();
    EXPECT_FALSE(good->priors_outvoted);
    ps.problem.frames[3].pan_deg = *ps.problem.frames[3].pan_deg + 12.0;  // ...but one
    const auto bad = SolveRotatingBundle(ps.problem, o);
    ASSERT_TRUE(bad.has_value()) << bad.error().ToString();
    EXPECT_TRUE(bad->priors_outvoted);
    ASSERT_TRUE(bad->frames[3].pan_prior_residual_deg.has_value());
    EXPECT_NEAR(*bad->frames[3].pan_prior_residual_deg, -12.0, 0.1);
    EXPECT_LT(std::abs(*bad->frames[2].pan_prior_residual_deg), 0.1);
  }
}

TEST(BundlePriors, FixedRotationsHoldTheGivenOrientation) {
  PriorScene ps = MiscalibratedHead(0.5, 61);
  for (size_t f = 0; f < ps.problem.frames.size(); ++f) ps.problem.frames[f].ref_from_cam = ps.scene.ref_from_cam[f];
  RotatingBundleOptions o;
  o.rotation_model = BundleRotationModel::kGeneral;
  o.square_pixels = o.zero_skew = true;
  o.fix_rotations = true;
  o.prior_sigma_deg = 0.0;  // allowed: the rotations are fixed
  const auto res = SolveRotatingBundle(ps.problem, o);
  ASSERT_TRUE(res.has_value()) << res.error().ToString();
  for (size_t f = 0; f < ps.problem.frames.size(); ++f) {
    EXPECT_LT(AngleBetween(res->frames[f].ref_from_cam, ps.scene.ref_from_cam[f]), 1e-12);
  }
  EXPECT_LT(RelErr(res->intrinsics[0].fx, 900.0), 1e-3);
}

// ---- Observability ----------------------------------------------------------------------------

// Hartley Section 12: rotation about the y axis alone leaves k_v free (K diag(1, a, 1) commutes
// with R_y), so fy is reported unobservable and gets no deviation, while fx stays determined.
TEST(BundleObservability, PanOnlyLeavesFyFree) {
  const ImageSize size{640, 480};
  const Intrinsics k{800.0, 800.0, 0.0, 320.0, 240.0};
  const BundleScene scene = MakePanTiltGridScene(size, {k, {}}, {0.0, 15.0, 30.0}, {0.0}, 60, 9);
  RotatingBundleProblem p = MakeBundleProblem(scene, 0.3, 2);
  RotatingBundleOptions o;
  o.rotation_model = BundleRotationModel::kGeneral;
  o.zero_skew = true;
  const auto res = SolveRotatingBundle(p, o);
  ASSERT_TRUE(res.has_value()) << res.error().ToString();
  EXPECT_THAT(res->unobservable, Contains("fy"));
  EXPECT_THAT(res->unobservable, Not(Contains("fx")));
  EXPECT_FALSE(res->stddev[0].fy.has_value());
  ASSERT_TRUE(res->stddev[0].fx.has_value());
  EXPECT_TRUE(std::isfinite(*res->stddev[0].fx));
  // Square pixels tie fy to fx and make everything observable again.
  o.square_pixels = true;
  const auto sq = SolveRotatingBundle(p, o);
  ASSERT_TRUE(sq.has_value());
  EXPECT_TRUE(sq->unobservable.empty()) << sq->unobservable.front();
}

TEST(BundleObservability, NoMotionLeavesTheIntrinsicsFree) {
  const ImageSize size{640, 480};
  const Intrinsics k{800.0, 800.0, 0.0, 320.0, 240.0};
  const BundleScene scene = MakePanTiltGridScene(size, {k, {}}, {0.0, 0.0, 0.0}, {0.0}, 30, 9);
  RotatingBundleProblem p = MakeBundleProblem(scene, 0.3, 2);
  RotatingBundleOptions o;
  o.square_pixels = o.zero_skew = true;
  const auto res = SolveRotatingBundle(p, o);
  ASSERT_TRUE(res.has_value()) << res.error().ToString();
  EXPECT_THAT(res->unobservable, Contains("focal"));
  EXPECT_THAT(res->unobservable, Contains("principal_point"));
  EXPECT_FALSE(res->stddev[0].fx.has_value());
  EXPECT_FALSE(res->stddev[0].cx.has_value());
}

// ---- Robust loss ------------------------------------------------------------------------------

TEST(BundleRobustLoss, HuberAndCauchyResistGrossOutliers) {
  const BundleScene scene = MakeHartleyConeScene(10, 30.0, 100, 13);
  RotatingBundleProblem p = MakeBundleProblem(scene, 0.5, 14);
  std::mt19937_64 rng(15);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (size_t i = 0; i < p.observations.size(); i += 20) p.observations[i].pixel += Eigen::Vector2d(40.0 * u(rng), 40.0 * u(rng));
  Perturb(&p, 16);
  RotatingBundleOptions o;
  o.square_pixels = o.zero_skew = true;
  const auto plain = SolveRotatingBundle(p, o);
  ASSERT_TRUE(plain.has_value());
  const double e_plain = std::abs(plain->intrinsics[0].fx - 1000.0);
  for (BundleLoss loss : {BundleLoss::kHuber, BundleLoss::kCauchy}) {
    o.loss = loss;
    o.loss_scale_px = 1.0;
    const auto robust = SolveRotatingBundle(p, o);
    ASSERT_TRUE(robust.has_value());
    const double e_robust = std::abs(robust->intrinsics[0].fx - 1000.0);
    ASSERT_TRUE(robust->stddev[0].fx.has_value());
    EXPECT_LT(e_robust, 4.0 * *robust->stddev[0].fx + 1.0) << static_cast<int>(loss);
    EXPECT_LT(e_robust, e_plain) << static_cast<int>(loss);
  }
}

// ---- Options ----------------------------------------------------------------------------------

TEST(BundleOptions, FixedPrincipalPointIsHeldAndHasNoDeviation) {
  const BundleScene scene = MakeHartleyConeScene(10, 30.0, 100, 17);
  RotatingBundleProblem p = MakeBundleProblem(scene, 0.0, 1);
  Perturb(&p, 18);
  p.groups[0].intrinsics.cx = 350.0;  // the true value, held
  p.groups[0].intrinsics.cy = 230.0;
  RotatingBundleOptions o;
  o.fixed.cx = o.fixed.cy = true;
  const auto res = SolveRotatingBundle(p, o);
  ASSERT_TRUE(res.has_value()) << res.error().ToString();
  EXPECT_EQ(res->intrinsics[0].cx, 350.0);
  EXPECT_EQ(res->intrinsics[0].cy, 230.0);
  EXPECT_LT(RelErr(res->intrinsics[0].fx, 1000.0), 1e-8);
  EXPECT_LT(RelErr(res->intrinsics[0].fy, 1000.0), 1e-8);
  EXPECT_FALSE(res->stddev[0].cx.has_value());
  EXPECT_TRUE(res->stddev[0].fx.has_value());
  EXPECT_TRUE(res->stddev[0].skew.has_value());
}

TEST(BundleOptions, IterationCapIsReported) {
  const BundleScene scene = MakeHartleyConeScene(10, 30.0, 100, 19);
  RotatingBundleProblem p = MakeBundleProblem(scene, 0.5, 20);
  Perturb(&p, 21);
  RotatingBundleOptions o;
  o.max_iterations = 1;
  const auto res = SolveRotatingBundle(p, o);
  ASSERT_TRUE(res.has_value()) << res.error().ToString();
  EXPECT_FALSE(res->converged);
  EXPECT_THAT(res->termination, ::testing::HasSubstr("NO_CONVERGENCE"));
  EXPECT_LE(res->iterations, 1);
}

// ---- Bad input --------------------------------------------------------------------------------

RotatingBundleProblem SmallProblem() {
  const BundleScene scene = MakeHartleyConeScene(4, 20.0, 40, 5);
  return MakeBundleProblem(scene, 0.2, 6);
}

TEST(BundleBadInput, OneFrame) {
  RotatingBundleProblem p = SmallProblem();
  p.frames.resize(1);
  std::erase_if(p.observations, [](const BundleObservation& o) { return o.frame != 0; });
  const auto res = SolveRotatingBundle(p);
  ASSERT_FALSE(res.has_value());
  EXPECT_EQ(res.error().code, Errc::kDegenerateMotion);
}

TEST(BundleBadInput, AllPointsIdentical) {
  RotatingBundleProblem p = SmallProblem();
  for (auto& ob : p.observations) ob.pixel = {100.0, 100.0};
  p.initial_rays.clear();
  const auto res = SolveRotatingBundle(p);
  ASSERT_FALSE(res.has_value());
  EXPECT_EQ(res.error().code, Errc::kDegenerateInput);
}

TEST(BundleBadInput, NonPositivePriorSigmaWithoutFixedRotations) {
  for (double sigma : {0.0, -1.0, std::nan("")}) {
    RotatingBundleProblem p = SmallProblem();
    for (auto& fr : p.frames) {
      fr.pan_deg = 1.0;
      fr.tilt_deg = 2.0;
    }
    RotatingBundleOptions o;
    o.prior_sigma_deg = sigma;
    const auto res = SolveRotatingBundle(p, o);
    ASSERT_FALSE(res.has_value()) << sigma;
    EXPECT_EQ(res.error().code, Errc::kInvalidArgument);
    EXPECT_THAT(res.error().message, ::testing::HasSubstr("prior sigma"));
    o.fix_rotations = true;
    EXPECT_TRUE(SolveRotatingBundle(p, o).has_value()) << sigma;
  }
}

TEST(BundleBadInput, NonFiniteAndOutOfRange) {
  {
    RotatingBundleProblem p = SmallProblem();
    p.observations[3].pixel.x() = std::numeric_limits<double>::infinity();
    const auto res = SolveRotatingBundle(p);
    ASSERT_FALSE(res.has_value());
    EXPECT_EQ(res.error().code, Errc::kNonFinite);
  }
  {
    RotatingBundleProblem p = SmallProblem();
    p.groups[0].intrinsics.cx = std::nan("");
    const auto res = SolveRotatingBundle(p);
    ASSERT_FALSE(res.has_value());
    EXPECT_EQ(res.error().code, Errc::kNonFinite);
  }
  {
    RotatingBundleProblem p = SmallProblem();
    p.observations[0].frame = 17;
    EXPECT_EQ(SolveRotatingBundle(p).error().code, Errc::kInvalidArgument);
  }
  {
    RotatingBundleProblem p = SmallProblem();
    p.frames[1].zoom_group = 2;
    EXPECT_EQ(SolveRotatingBundle(p).error().code, Errc::kInvalidArgument);
  }
  {
    RotatingBundleProblem p = SmallProblem();
    p.frames[1].ref_from_cam(0, 0) += 0.1;  // not a rotation
    EXPECT_EQ(SolveRotatingBundle(p).error().code, Errc::kInvalidArgument);
  }
  {
    RotatingBundleProblem p = SmallProblem();
    p.groups[0].intrinsics.fx = -5.0;
    EXPECT_EQ(SolveRotatingBundle(p).error().code, Errc::kInvalidArgument);
  }
  {
    RotatingBundleProblem p = SmallProblem();
    RotatingBundleOptions o;
    o.loss = BundleLoss::kHuber;
    o.loss_scale_px = 0.0;
    EXPECT_EQ(SolveRotatingBundle(p, o).error().code, Errc::kInvalidArgument);
    o.loss_scale_px = 1.0;
    o.estimate_pan_scale = true;  // no priors
    EXPECT_EQ(SolveRotatingBundle(p, o).error().code, Errc::kInvalidArgument);
  }
  {
    RotatingBundleProblem p = SmallProblem();
    p.observations.push_back(p.observations.front());  // the same point twice in one frame
    EXPECT_EQ(SolveRotatingBundle(p).error().code, Errc::kInvalidArgument);
  }
  {
    RotatingBundleProblem p = SmallProblem();
    p.observations.clear();
    EXPECT_EQ(SolveRotatingBundle(p).error().code, Errc::kTooFewPoints);
  }
}

TEST(BundleBadInput, RayBehindACameraIsAnErrorNotACrash) {
  RotatingBundleProblem p = SmallProblem();
  p.initial_rays[p.observations[0].point] *= -1.0;
  const auto res = SolveRotatingBundle(p);
  ASSERT_FALSE(res.has_value());
  EXPECT_EQ(res.error().code, Errc::kDegenerateInput);
}

}  // namespace
}  // namespace ptzcal::calib
