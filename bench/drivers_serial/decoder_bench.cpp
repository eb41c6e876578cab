// Benchmarks of the serial PTZ drivers: decoder throughput in MB/s (Pelco-D stream
// decoder, VISCA framer + reply parser) on a realistic mix of frames and noise, and the latency
// from a driver call to the last byte of its command arriving on the pty master (no baud pacing
// on a pty: this is what the driver itself adds).
#include <benchmark/benchmark.h>
#include <poll.h>
#include <unistd.h>

#include <atomic>
#include <random>
#include <thread>
#include <vector>

#include "drivers/pelco_d/pelco_d_codec.h"
#include "drivers/pelco_d/pelco_d_driver.h"
#include "drivers/serial/pty.h"
#include "drivers/visca/visca_codec.h"
#include "drivers/visca/visca_driver.h"

namespace ptzcal::drivers {
namespace {

std::vector<uint8_t> PelcoStream(size_t bytes) {
  std::mt19937 rng(1);
  std::uniform_int_distribution<int> b(0, 255);
  std::vector<uint8_t> s;
  while (s.size() < bytes) {
    auto f = pelco_d::PositionResponse(1, pelco_d::Op::kPanResponse, static_cast<uint16_t>(b(rng) << 8 | b(rng))).Bytes();
    s.insert(s.end(), f.begin(), f.end());
    if (b(rng) < 32)
      for (int i = 0; i < 5; ++i) s.push_back(static_cast<uint8_t>(b(rng)));  // occasional garbage
  }
  return s;
}

std::vector<uint8_t> ViscaStream(size_t bytes) {
  std::mt19937 rng(2);
  std::uniform_int_distribution<int> v(-32768, 32767), b(0, 255);
  std::vector<uint8_t> s;
  while (s.size() < bytes) {
    auto p = b(rng) < 128 ? visca::EncodePanTiltPosition(1, v(rng), v(rng)) : visca::EncodeAck(1, 1 + b(rng) % 2);
    s.insert(s.end(), p.begin(), p.end());
    if (b(rng) < 32)
      for (int i = 0; i < 5; ++i) s.push_back(static_cast<uint8_t>(b(rng)));
  }
  return s;
}

void BM_PelcoDStreamDecoder(benchmark::State& state) {
  auto stream = PelcoStream(1 << 20);
  size_t frames = 0;
  for (auto _ : state) {
    pelco_d::StreamDecoder d;
    for (size_t i = 0; i < stream.size(); i += 64) {
      d.Feed(std::span<const uint8_t>(stream.data() + i, std::min<size_t>(64, stream.size() - i)));
      while (auto f = d.Next()) ++frames;
    }
  }
  benchmark::DoNotOptimize(frames);
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * stream.size()));
}
BENCHMARK(BM_PelcoDStreamDecoder)->Unit(benchmark::kMillisecond);

void BM_ViscaFramerAndParser(benchmark::State& state) {
  auto stream = ViscaStream(1 << 20);
  size_t replies = 0;
  for (auto _ : state) {
    visca::Framer f;
    for (size_t i = 0; i < stream.size(); i += 64) {
      f.Feed(std::span<const uint8_t>(stream.data() + i, std::min<size_t>(64, stream.size() - i)));
      while (auto p = f.Next())
        if (visca::ParseReply(p->bytes)) ++replies;
    }
  }
  benchmark::DoNotOptimize(replies);
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * stream.size()));
}
BENCHMARK(BM_ViscaFramerAndParser)->Unit(benchmark::kMillisecond);

// Reads until n bytes arrived on the master (bounded to 1 s).
void ReadN(int fd, size_t n) {
  uint8_t buf[256];
  size_t got = 0;
  while (got < n) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 1000) <= 0) return;
    ssize_t r = ::read(fd, buf, sizeof buf);
    if (r > 0) got += static_cast<size_t>(r);
  }
}

// Call to last byte on the master: Pelco-D set pan (7 bytes), no reply expected.
void BM_PelcoDCallToLastByte(benchmark::State& state) {
  auto pty = Pty::Create();
  PelcoDOptions o;
  o.serial.path = pty->slave_path();
  o.expect_replies = false;
  PelcoDDriver d(o);
  if (!d.Open()) {
    state.SkipWithError("open failed");
    return;
  }
  AbsoluteMove m;
  double pan = 0;
  for (auto _ : state) {
    m.pan_deg = pan = pan > 100 ? 0 : pan + 1;
    if (!d.MoveAbsolute(m)) state.SkipWithError("move failed");
    ReadN(pty->master(), 7);
  }
}
BENCHMARK(BM_PelcoDCallToLastByte)->Unit(benchmark::kMicrosecond)->UseRealTime();

// Call to last byte: VISCA home (5 bytes); a peer thread ACKs and completes it so the call returns;
// the time is taken when the peer has framed the command's last byte on the master.
void BM_ViscaCallToLastByte(benchmark::State& state) {
  auto pty = Pty::Create();
  int master = pty->master();
  // A minimal peer: answer address set and IF_Clear, then ACK+complete every command.
  std::atomic<bool> quit{false};
  std::atomic<int64_t> last_byte_ns{0};
  std::thread peer([&] {
    visca::Framer f;
    uint8_t buf[256];
    while (!quit) {
      pollfd p{master, POLLIN, 0};
      if (::poll(&p, 1, 20) <= 0) continue;
      ssize_t n = ::read(master, buf, sizeof buf);
      if (n <= 0) continue;
      f.Feed(std::span<const uint8_t>(buf, static_cast<size_t>(n)));
      while (auto pk = f.Next()) {
        last_byte_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch()).count();
        std::vector<uint8_t> r;
        if (pk->bytes == visca::AddressSet()) r = {0x88, 0x30, 0x02, 0xFF};
        else if (pk->bytes == visca::IfClearBroadcast()) r = pk->bytes;
        else {
          r = visca::EncodeAck(1, 1);
          auto c = visca::EncodeCompletion(1, 1);
          r.insert(r.end(), c.begin(), c.end());
        }
        ssize_t w = ::write(master, r.data(), r.size());
        (void)w;
      }
    }
  });
  SerialConfig sc;
  sc.path = pty->slave_path();
  ViscaOptions o;
  o.model = *visca::FindViscaModel("evi-d70");
  auto d = MakeSerialViscaDriver(sc, o);
  if (!d->Open()) {
    state.SkipWithError("open failed");
  } else {
    for (auto _ : state) {
      auto t0 = std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch()).count();
      if (!d->Home()) state.SkipWithError("home failed");
      state.SetIterationTime((last_byte_ns.load() - t0) * 1e-9);
      if (!d->WaitIdle(1000)) state.SkipWithError("wait failed");
    }
  }
  quit = true;
  peer.join();
}
BENCHMARK(BM_ViscaCallToLastByte)->Unit(benchmark::kMicrosecond)->UseManualTime();

}  // namespace
}  // namespace ptzcal::drivers

BENCHMARK_MAIN();
