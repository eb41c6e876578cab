#include "drivers/mock/mock_spec.h"

#include "drivers/common/clock.h"
#include "drivers/mock/mock_ptz.h"
#include "drivers/mock/synthetic_frame_source.h"

namespace ptzcal::drivers {
namespace {

Clock* ClockOf(const DriverContext& context) { return context.clock ? context.clock : &MonotonicClock(); }

Result<std::unique_ptr<PtzDriver>> MakeMock(const OptionValues&, const DriverContext& context) {
  const MockPtzOptions head = context.mock_head ? *context.mock_head : MockPtzOptions{};
  return std::unique_ptr<PtzDriver>(std::make_unique<MockPtz>(head, ClockOf(context)));
}

TruePoseFn MockTruePose(PtzDriver& made) {
  auto* mock = static_cast<MockPtz*>(&made);
  return [mock] {
    const MockPose p = mock->TruePose();
    return TruePose{p.pan_deg, p.tilt_deg, p.zoom};
  };
}

Result<std::unique_ptr<FrameSource>> MakeSynthetic(const OptionValues&, const DriverContext& context,
                                                   TruePoseFn true_pose) {
  if (!true_pose)
    return MakeError(Errc::kInvalidArgument, "the synthetic frames need a head whose true pose is known");
  const SyntheticCamera camera = context.mock_camera ? *context.mock_camera : SyntheticCamera{};
  auto pose = [true_pose] {
    const TruePose p = true_pose();
    MockPose m;
    m.pan_deg = p.pan_deg;
    m.tilt_deg = p.tilt_deg;
    m.zoom = p.zoom;
    return m;
  };
  return std::unique_ptr<FrameSource>(std::make_unique<SyntheticFrameSource>(camera, pose, ClockOf(context)));
}

}  // namespace

const PtzDriverSpec& MockDriverSpec() {
  static const PtzDriverSpec spec = [] {
    PtzDriverSpec s;
    s.name = "mock";
    s.summary = "the simulated head of the [mock] section (no hardware)";
    s.make = MakeMock;
    s.true_pose = MockTruePose;
    return s;
  }();
  return spec;
}

const FrameSourceSpec& MockFrameSourceSpec() {
  static const FrameSourceSpec spec = [] {
    FrameSourceSpec s;
    s.name = "mock";
    s.summary = "synthetic frames of the [mock] camera, rendered where the head really points";
    s.needs_true_pose = true;
    s.make = MakeSynthetic;
    return s;
  }();
  return spec;
}

}  // namespace ptzcal::drivers
