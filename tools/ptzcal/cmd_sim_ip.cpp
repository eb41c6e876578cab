// `ptzcal sim-ip`: a simulated IP PTZ camera in one process: the ONVIF device, media and PTZ
// services (tools/onvif_sim, SOAP over HTTP) and the RTSP stream (tools/rtsp_sim) over one shared
// simulated head, so that the stream shows where the PTZ service moved the head. For the demo of
// the IP path and for bring-up of ptzcald's onvif driver and rtsp frames without a camera.
#include <signal.h>
#include <time.h>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <string>

#include "tools/onvif_sim/onvif_sim_server.h"
#include "tools/onvif_sim/simulated_head.h"
#include "tools/ptzcal/command.h"
#include "tools/rtsp_sim/rtsp_sim_server.h"

namespace ptzcal::tools {
namespace {

constexpr const char* kHelp = R"(usage: ptzcal sim-ip [options]

Runs a simulated IP PTZ camera until interrupted (or for --duration-s): an ONVIF server (device,
media and PTZ services; WS-Security UsernameToken and HTTP digest) and an RTSP stream of what its
head points at, rendered from a synthetic scene. Prints the two URLs and a ptzcald.toml snippet.

  --bind ADDR             address both servers listen on (default 127.0.0.1)
  --onvif-port N          ONVIF HTTP port (default 8080; 0: any free port)
  --rtsp-port N           RTSP port (default 8554; 0: any free port)
  --username U            ONVIF user (default admin)
  --password P            ONVIF password (default secret)
  --auth A                ws-security, http-digest, either (default) or none
  --size WxH              stream size in pixels (default 640x480)
  --focal-px F            the hidden camera's focal length at the wide end, px (default 900)
  --focal-tele-px F       at the tele end (default 3 x --focal-px)
  --fps N                 stream frame rate (default 15)
  --encoding E            mjpeg (default) or h264
  --noise SIGMA           sensor noise, grey levels (default 1)
  --seed N                scene seed (default 1)
  --duration-s S          stop after S seconds (default 0: at SIGINT or SIGTERM)
)";

int Usage(const std::string& msg) {
  std::fprintf(stderr, "ptzcal sim-ip: %s\n", msg.c_str());
  return kExitUsage;
}

bool ParseSize(const std::string& s, int* w, int* h) {
  const size_t x = s.find('x');
  if (x == std::string::npos) return false;
  auto a = std::from_chars(s.data(), s.data() + x, *w);
  auto b = std::from_chars(s.data() + x + 1, s.data() + s.size(), *h);
  return a.ec == std::errc() && a.ptr == s.data() + x && b.ec == std::errc() && b.ptr == s.data() + s.size() &&
         *w >= 64 && *h >= 48 && *w <= 4096 && *h <= 4096;
}

int Run(std::span<const std::string> args) {
  ArgParser p({"help"}, {"bind", "onvif-port", "rtsp-port", "username", "password", "auth", "size", "focal-px",
                         "focal-tele-px", "fps", "encoding", "noise", "seed", "duration-s"});
  if (auto e = p.Parse(args)) return Usage(*e);
  if (p.Has("help")) {
    std::fputs(kHelp, stdout);
    return kExitOk;
  }
  sim_ip::OnvifSimOptions onvif;
  sim_ip::RtspSimOptions rtsp;
  onvif.bind_address = rtsp.bind_address = p.Get("bind").value_or("127.0.0.1");
  long onvif_port = 8080, rtsp_port = 8554, fps = 15, seed = 1;
  double focal = 900.0, tele = 0.0, noise = 1.0, duration_s = 0.0;
  for (auto e : {p.GetInt("onvif-port", &onvif_port), p.GetInt("rtsp-port", &rtsp_port), p.GetInt("fps", &fps),
                 p.GetInt("seed", &seed), p.GetDouble("focal-px", &focal), p.GetDouble("focal-tele-px", &tele),
                 p.GetDouble("noise", &noise), p.GetDouble("duration-s", &duration_s)})
    if (e) return Usage(*e);
  if (onvif_port < 0 || onvif_port > 65535 || rtsp_port < 0 || rtsp_port > 65535) return Usage("ports are 0..65535");
  if (fps < 1 || fps > 60) return Usage("--fps: 1..60");
  if (!(focal > 10.0) || (tele != 0.0 && !(tele >= focal))) return Usage("--focal-px > 10 and --focal-tele-px >= it");
  if (noise < 0.0 || duration_s < 0.0) return Usage("--noise and --duration-s are >= 0");
  onvif.port = static_cast<uint16_t>(onvif_port);
  rtsp.port = static_cast<uint16_t>(rtsp_port);
  if (auto u = p.Get("username")) onvif.username = *u;
  if (auto pw = p.Get("password")) onvif.password = *pw;
  if (auto a = p.Get("auth")) {
    if (*a == "ws-security") onvif.auth = sim_ip::OnvifAuth::kWsSecurity;
    else if (*a == "http-digest") onvif.auth = sim_ip::OnvifAuth::kHttpDigest;
    else if (*a == "either") onvif.auth = sim_ip::OnvifAuth::kEither;
    else if (*a == "none") onvif.auth = sim_ip::OnvifAuth::kNone;
    else return Usage("--auth: ws-security, http-digest, either or none");
  }
  if (auto s = p.Get("size")) {
    if (!ParseSize(*s, &rtsp.camera.image_size.width, &rtsp.camera.image_size.height))
      return Usage("--size: WxH, 64x48 .. 4096x4096");
  }
  if (auto e = p.Get("encoding")) {
    if (*e == "mjpeg") rtsp.encoding = sim_ip::RtspSimEncoding::kMjpeg;
    else if (*e == "h264") rtsp.encoding = sim_ip::RtspSimEncoding::kH264;
    else return Usage("--encoding: mjpeg or h264");
  }
  rtsp.fps = static_cast<int>(fps);
  rtsp.camera.focal_wide_px = focal;
  rtsp.camera.focal_tele_px = tele > 0.0 ? tele : 3.0 * focal;
  rtsp.camera.cx = rtsp.camera.image_size.width / 2.0;
  rtsp.camera.cy = rtsp.camera.image_size.height / 2.0;
  rtsp.camera.noise_sigma = noise;
  rtsp.camera.scene_seed = static_cast<uint64_t>(seed);

  // SIGINT/SIGTERM are taken synchronously below: blocked before any server thread starts.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  sim_ip::SimulatedHead head;
  sim_ip::RtspSimServer stream(
      [&head] {
        const sim_ip::SimulatedHeadState s = head.State();
        return drivers::TruePose{s.pan_deg, s.tilt_deg, s.zoom};
      },
      rtsp);
  if (auto r = stream.Start(); !r) {
    std::fprintf(stderr, "ptzcal sim-ip: %s\n", r.error().ToString().c_str());
    return kExitFailure;
  }
  sim_ip::OnvifSimServer service(head, onvif);
  service.SetStreamUri(stream.url());
  if (auto r = service.Start(); !r) {
    std::fprintf(stderr, "ptzcal sim-ip: %s\n", r.error().ToString().c_str());
    return kExitFailure;
  }
  std::printf("onvif: %s\nrtsp: %s\n", service.device_url().c_str(), stream.url().c_str());
  std::printf(
      "camera: %dx%d, focal %.1f px (wide) .. %.1f px (tele), principal point (%.1f, %.1f)\n\n"
      "# ptzcald.toml\n[ptz]\ndriver = \"onvif\"\nurl = \"%s\"\nusername = \"%s\"\npassword = \"%s\"\n"
      "pan_range_deg = [%.1f, %.1f]\ntilt_range_deg = [%.1f, %.1f]\n\n"
      "[frames]\nsource = \"rtsp\"\nurl = \"%s\"\n",
      rtsp.camera.image_size.width, rtsp.camera.image_size.height, rtsp.camera.focal_wide_px,
      rtsp.camera.focal_tele_px, rtsp.camera.cx, rtsp.camera.cy, service.device_url().c_str(), onvif.username.c_str(),
      onvif.password.c_str(), onvif.pan_range_deg.min, onvif.pan_range_deg.max, onvif.tilt_range_deg.min,
      onvif.tilt_range_deg.max, stream.url().c_str());
  std::fflush(stdout);

  if (duration_s > 0.0) {
    timespec limit{static_cast<time_t>(duration_s), static_cast<long>(std::fmod(duration_s, 1.0) * 1e9)};
    sigtimedwait(&stop_signals, nullptr, &limit);
  } else {
    int sig = 0;
    sigwait(&stop_signals, &sig);
  }
  service.Stop();
  stream.Stop();
  return kExitOk;
}

const RegisterCommand kRegister("sim-ip", "a simulated ONVIF PTZ camera with its RTSP stream (demo, bring-up)", Run);

}  // namespace
}  // namespace ptzcal::tools
