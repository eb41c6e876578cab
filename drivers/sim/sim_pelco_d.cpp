#include "drivers/sim/sim_pelco_d.h"

#include <cmath>

namespace ptzcal::drivers::sim {
namespace {

using pelco_d::Frame;
using pelco_d::Op;

double Unwrap(uint16_t w) { return w > 18000 ? static_cast<double>(w) - 36000.0 : static_cast<double>(w); }

}  // namespace

SimPelcoDDome::SimPelcoDDome(SimPelcoDOptions options)
    : SimDevice(options.link_path), options_(std::move(options)), pan_(options_.pan), tilt_(options_.tilt),
      zoom_(options_.zoom) {}

SimPelcoDDome::~SimPelcoDDome() { Shutdown(); }

double SimPelcoDDome::pan_deg() const { std::lock_guard l(mutex_); return pan_.position(); }
double SimPelcoDDome::tilt_deg() const { std::lock_guard l(mutex_); return tilt_.position(); }
double SimPelcoDDome::zoom_raw() const { std::lock_guard l(mutex_); return zoom_.position(); }
bool SimPelcoDDome::moving() const { std::lock_guard l(mutex_); return Busy(); }
int SimPelcoDDome::last_speed_pan() const { std::lock_guard l(mutex_); return last_speed_pan_; }
std::vector<Frame> SimPelcoDDome::frames_received() const { std::lock_guard l(mutex_); return received_; }

void SimPelcoDDome::SetPose(double pan_deg, double tilt_deg, double zoom_raw) {
  std::lock_guard l(mutex_);
  pan_.set_position(pan_deg);
  tilt_.set_position(tilt_deg);
  zoom_.set_position(zoom_raw);
}

bool SimPelcoDDome::Busy() const { return pan_.moving() || tilt_.moving() || zoom_.moving(); }

void SimPelcoDDome::OnTick(double dt_s) {
  pan_.Advance(dt_s);
  tilt_.Advance(dt_s);
  zoom_.Advance(dt_s);
}

void SimPelcoDDome::OnBytes(std::span<const uint8_t> bytes) {
  decoder_.Feed(bytes);
  while (auto f = decoder_.Next()) {
    auto b = f->frame.Bytes();
    RecordReceived(std::vector<uint8_t>(b.begin(), b.end()));
    if (f->frame.address != options_.address) continue;
    received_.push_back(f->frame);
    Handle(f->frame);
  }
}

uint16_t SimPelcoDDome::Word(double deg, int sign) const {
  // The encoder reads in steps of 0.01 degree.
  long v = std::lround(sign * deg * 100.0) % 36000;
  if (v < 0) v += 36000;
  return static_cast<uint16_t>(v);
}

void SimPelcoDDome::Handle(const Frame& f) {
  auto reply7 = [&](Op op, uint16_t value) {
    auto b = pelco_d::PositionResponse(options_.address, op, value).Bytes();
    Reply(std::vector<uint8_t>(b.begin(), b.end()));
  };
  auto general = [&] {
    if (!options_.general_replies) return;
    auto b = pelco_d::GeneralReply(f, 0);
    Reply(std::vector<uint8_t>(b.begin(), b.end()));
  };
  if (!f.IsExtended()) {
    if (f.cmd1 & pelco_d::kCmd1Sense) {  // camera on / auto scan: accepted, no motion
      general();
      return;
    }
    double pan_v = 0, tilt_v = 0, zoom_v = 0;
    double pan_fraction = f.data1 > pelco_d::kMaxSpeed ? 1.0 : f.data1 / 63.0;
    last_speed_pan_ = f.data1;
    if (f.cmd2 & pelco_d::kCmd2PanRight) pan_v = pan_fraction * options_.pan_sign;
    if (f.cmd2 & pelco_d::kCmd2PanLeft) pan_v = -pan_fraction * options_.pan_sign;
    if (f.cmd2 & pelco_d::kCmd2TiltUp) tilt_v = f.data2 / 63.0;
    if (f.cmd2 & pelco_d::kCmd2TiltDown) tilt_v = -f.data2 / 63.0;
    if (f.cmd2 & pelco_d::kCmd2ZoomTele) zoom_v = (zoom_speed_ + 1) / 4.0;
    if (f.cmd2 & pelco_d::kCmd2ZoomWide) zoom_v = -(zoom_speed_ + 1) / 4.0;
    pan_.SetVelocity(pan_v);
    tilt_.SetVelocity(tilt_v);
    zoom_.SetVelocity(zoom_v);
    general();
    return;
  }
  switch (static_cast<Op>(f.cmd2)) {
    case Op::kSetPan: pan_.SetTarget(options_.pan_sign * Unwrap(f.Word()) / 100.0); general(); break;
    case Op::kSetTilt: tilt_.SetTarget(options_.tilt_sign * Unwrap(f.Word()) / 100.0); general(); break;
    case Op::kSetZoom: zoom_.SetTarget(f.Word()); general(); break;
    case Op::kQueryPan: if (options_.answer_queries) reply7(Op::kPanResponse, Word(pan_.position(), options_.pan_sign)); break;
    case Op::kQueryTilt: if (options_.answer_queries) reply7(Op::kTiltResponse, Word(tilt_.position(), options_.tilt_sign)); break;
    case Op::kQueryZoom:
      if (options_.answer_queries) reply7(Op::kZoomResponse, static_cast<uint16_t>(std::lround(zoom_.position())));
      break;
    case Op::kQuery:
      if (options_.answer_queries) {
        auto b = pelco_d::PartNumberReply(f, options_.part_number);
        Reply(std::vector<uint8_t>(b.begin(), b.end()));
      }
      break;
    case Op::kSetPreset: presets_[f.data2] = {pan_.position(), tilt_.position(), zoom_.position()}; general(); break;
    case Op::kClearPreset: presets_.erase(f.data2); general(); break;
    case Op::kGoToPreset:
      if (f.data2 == 0x22) {
        pan_.SetTarget(0.0);
      } else if (auto it = presets_.find(f.data2); it != presets_.end()) {
        pan_.SetTarget(it->second[0]);
        tilt_.SetTarget(it->second[1]);
        zoom_.SetTarget(it->second[2]);
      }
      general();
      break;
    case Op::kZoomSpeed: zoom_speed_ = f.data2 & 3; general(); break;
    default: general(); break;
  }
}

}  // namespace ptzcal::drivers::sim
