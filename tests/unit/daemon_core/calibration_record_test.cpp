// The calibration record's JSON: the head field, its nulls for unpinned terms, and records
// written before it existed.
#include "daemon/core/calibration_record.h"

#include <gtest/gtest.h>

namespace ptzcal::daemon {
namespace {

CalibrationRecord Sample() {
  CalibrationRecord r;
  r.sequence = 3;
  r.job = 7;
  r.image_size = {640, 480};
  ZoomCalibration z;
  z.intrinsics = calib::Intrinsics::SquarePixels(700, 322, 238);
  z.distortion.model = calib::DistortionModel::kPoly;
  z.pan_scale = 0.99602;
  z.tilt_scale = 1.00301;
  r.zooms.push_back(z);
  return r;
}

TEST(CalibrationRecordHead, RoundTripsWithUnpinnedTermsAsNullAndTheirReason) {
  CalibrationRecord r = Sample();
  HeadRecord h;
  h.geometry = {0.99602, 1.00301, -0.7021, 0.3, 0.2, 0.5};
  for (int i = 0; i < calib::kNumHeadTerms; ++i) h.uncertainty[i].stddev = 0.001 * (i + 1);
  h.uncertainty[4] = {std::nullopt, "trunnion and camera roll are confounded when nothing tilts"};
  h.geometry.trunnion_deg = 0.0;
  r.head = h;
  const nlohmann::json j = ToJson(r);
  EXPECT_EQ(j["schema_version"], 1);
  EXPECT_TRUE(j["head"]["trunnion_deg"].is_null());
  EXPECT_TRUE(j["head"]["stddev"]["trunnion_deg"].is_null());
  EXPECT_EQ(j["head"]["unpinned"]["trunnion_deg"], "trunnion and camera roll are confounded when nothing tilts");
  EXPECT_DOUBLE_EQ(j["head"]["tilt_offset_deg"].get<double>(), -0.7021);
  EXPECT_DOUBLE_EQ(j["head"]["stddev"]["camera_roll_deg"].get<double>(), 0.006);
  auto back = CalibrationRecordFromJson(j);
  ASSERT_TRUE(back) << back.error();
  ASSERT_TRUE(back->head);
  EXPECT_FALSE(back->head->Pinned(4));
  EXPECT_EQ(back->head->uncertainty[4].reason, "trunnion and camera roll are confounded when nothing tilts");
  EXPECT_TRUE(back->head->Pinned(3));
  EXPECT_DOUBLE_EQ(back->head->geometry.collimation_deg, 0.3);
  EXPECT_DOUBLE_EQ(*back->head->uncertainty[0].stddev, 0.001);
  EXPECT_EQ(ToJson(*back), j);
}

TEST(CalibrationRecordHead, ARecordWithoutHeadStaysValid) {
  const nlohmann::json j = ToJson(Sample());
  EXPECT_FALSE(j.contains("head"));
  auto back = CalibrationRecordFromJson(j);
  ASSERT_TRUE(back) << back.error();
  EXPECT_FALSE(back->head);
}

TEST(CalibrationRecordHead, RejectsAValueWithANullStddevAndABadScale) {
  CalibrationRecord r = Sample();
  HeadRecord h;
  for (auto& u : h.uncertainty) u.stddev = 0.01;
  r.head = h;
  nlohmann::json j = ToJson(r);
  j["head"]["stddev"]["pan_scale"] = nullptr;
  auto bad = CalibrationRecordFromJson(j);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().find("stddev.pan_scale"), std::string::npos) << bad.error();
  j = ToJson(r);
  j["head"]["tilt_scale"] = -1.0;
  EXPECT_FALSE(CalibrationRecordFromJson(j));
  j = ToJson(r);
  j["head"].erase("collimation_deg");
  EXPECT_FALSE(CalibrationRecordFromJson(j));
}

}  // namespace
}  // namespace ptzcal::daemon
