// Fuzz-style tests of every decoder, bounded to seconds and part of the normal suite (and of the
// ASan+UBSan debug preset): 10^6 random and mutated bytes each, with valid frames planted at
// known offsets. Every planted frame must be found, except where the noise itself forms a valid
// frame that overlaps it; those are counted and each one is checked to be exactly that case.
#include <gtest/gtest.h>

#include <cstdio>
#include <map>
#include <random>
#include <vector>

#include "drivers/pelco_d/pelco_d_codec.h"
#include "drivers/visca/visca_codec.h"

namespace ptzcal::drivers {
namespace {

using Bytes = std::vector<uint8_t>;
constexpr size_t kStreamBytes = 1'000'000;

struct Planted {
  uint64_t offset;
  Bytes bytes;
};

// Noise: random bytes with the sync/terminator byte over-represented, plus mutated copies of
// valid frames (one byte changed, truncated, or duplicated bytes).
void AppendNoise(std::mt19937& rng, Bytes& out, const Bytes& sample) {
  std::uniform_int_distribution<int> kind(0, 3), len(0, 24), byte(0, 255), coin(0, 7);
  switch (kind(rng)) {
    case 0:
    case 1: {
      int n = len(rng);
      for (int i = 0; i < n; ++i) out.push_back(coin(rng) == 0 ? 0xFF : static_cast<uint8_t>(byte(rng)));
      break;
    }
    case 2: {
      Bytes m = sample;
      m[std::uniform_int_distribution<size_t>(0, m.size() - 1)(rng)] ^= static_cast<uint8_t>(1 + byte(rng) % 255);
      out.insert(out.end(), m.begin(), m.end());
      break;
    }
    default: {
      size_t cut = std::uniform_int_distribution<size_t>(1, sample.size() - 1)(rng);
      out.insert(out.end(), sample.begin(), sample.begin() + static_cast<long>(cut));
      break;
    }
  }
}

template <typename MakeFrame>
std::vector<Planted> BuildStream(std::mt19937& rng, Bytes& stream, MakeFrame make) {
  std::vector<Planted> planted;
  while (stream.size() < kStreamBytes) {
    AppendNoise(rng, stream, make(rng));
    Bytes f = make(rng);
    planted.push_back({stream.size(), f});
    stream.insert(stream.end(), f.begin(), f.end());
  }
  return planted;
}

// Feeds the stream in random chunk sizes, as reads from a tty return it.
template <typename Decoder, typename Drain>
void FeedInChunks(std::mt19937& rng, const Bytes& stream, Decoder& d, Drain drain) {
  std::uniform_int_distribution<size_t> chunk(1, 64);
  size_t i = 0;
  while (i < stream.size()) {
    size_t n = std::min(chunk(rng), stream.size() - i);
    d.Feed(std::span<const uint8_t>(stream.data() + i, n));
    drain();
    i += n;
  }
}

TEST(DecoderFuzzTest, PelcoDStreamFindsEveryPlantedFrameUnlessNoiseOverlapsIt) {
  std::mt19937 rng(20261212);
  std::uniform_int_distribution<int> byte(0, 255);
  auto make = [&](std::mt19937& r) {
    pelco_d::Frame f{static_cast<uint8_t>(1 + byte(r) % 255), static_cast<uint8_t>(byte(r)), static_cast<uint8_t>(byte(r)),
                     static_cast<uint8_t>(byte(r)), static_cast<uint8_t>(byte(r))};
    auto a = f.Bytes();
    return Bytes(a.begin(), a.end());
  };
  Bytes stream;
  auto planted = BuildStream(rng, stream, make);
  std::map<uint64_t, Bytes> found;
  pelco_d::StreamDecoder d;
  FeedInChunks(rng, stream, d, [&] {
    while (auto f = d.Next()) {
      auto a = f->frame.Bytes();
      // Every frame reported is checksum-valid and sits in the stream where it says.
      ASSERT_TRUE(pelco_d::DecodeFrame(a));
      ASSERT_TRUE(std::equal(a.begin(), a.end(), stream.begin() + static_cast<long>(f->offset)));
      found[f->offset] = Bytes(a.begin(), a.end());
    }
  });
  int missed_overlapped = 0;
  for (const auto& p : planted) {
    if (found.count(p.offset)) continue;
    // Missed: a noise-formed valid frame must start within the 6 bytes before it.
    bool overlapped = false;
    for (uint64_t q = p.offset >= 6 ? p.offset - 6 : 0; q < p.offset; ++q) overlapped = overlapped || found.count(q);
    EXPECT_TRUE(overlapped) << "planted frame at " << p.offset << " lost without an overlapping valid frame";
    ++missed_overlapped;
  }
  size_t spurious = found.size() - (planted.size() - missed_overlapped);
  std::printf("pelco-d: %zu bytes, %zu planted, %d lost to an overlapping noise frame, %zu noise-formed frames\n",
              stream.size(), planted.size(), missed_overlapped, spurious);
  EXPECT_GT(planted.size(), 20000u);
  EXPECT_LT(missed_overlapped, static_cast<int>(planted.size() / 50));
}

TEST(DecoderFuzzTest, ViscaFramerFindsEveryPlantedPacketUnlessNoiseOverlapsIt) {
  std::mt19937 rng(52381);
  std::uniform_int_distribution<int> sender(1, 7), socket(0, 2), v16(-32768, 32767), pick(0, 5);
  auto make = [&](std::mt19937& r) -> Bytes {
    switch (pick(r)) {
      case 0: return visca::EncodeAck(sender(r), 1 + socket(r) % 2);
      case 1: return visca::EncodeCompletion(sender(r), 1 + socket(r) % 2);
      case 2: return visca::EncodeError(sender(r), socket(r), visca::ErrorCode::kNotExecutable);
      case 3: return visca::EncodePanTiltPosition(sender(r), v16(r), v16(r));
      case 4: return *visca::PanTiltAbsolute(sender(r), 0x18, 0x14, v16(r), v16(r));
      default: return *visca::ZoomDirect(sender(r), static_cast<uint16_t>(v16(r)));
    }
  };
  Bytes stream;
  auto planted = BuildStream(rng, stream, make);
  std::map<uint64_t, Bytes> found;
  visca::Framer f;
  size_t parsed = 0;
  FeedInChunks(rng, stream, f, [&] {
    while (auto p = f.Next()) {
      ASSERT_LE(p->bytes.size(), visca::kMaxPacket);
      ASSERT_TRUE(std::equal(p->bytes.begin(), p->bytes.end(), stream.begin() + static_cast<long>(p->offset)));
      if (visca::ParseReply(p->bytes)) ++parsed;  // must not crash on any framed garbage
      found[p->offset] = p->bytes;
    }
  });
  int missed_overlapped = 0;
  for (const auto& p : planted) {
    auto it = found.find(p.offset);
    if (it != found.end() && it->second == p.bytes) continue;
    bool overlapped = false;
    for (const auto& [q, b] : found) overlapped = overlapped || (q < p.offset + p.bytes.size() && q + b.size() > p.offset);
    EXPECT_TRUE(overlapped) << "planted packet at " << p.offset << " lost";
    ++missed_overlapped;
  }
  std::printf("visca: %zu bytes, %zu planted, %d lost to overlapping noise, %zu framed, %zu parse as replies\n",
              stream.size(), planted.size(), missed_overlapped, found.size(), parsed);
  EXPECT_GT(planted.size(), 20000u);
  EXPECT_EQ(missed_overlapped, 0) << "a header byte always restarts a packet, so noise cannot hide one";
}

TEST(DecoderFuzzTest, OneShotDecodersSurviveRandomAndMutatedInput) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> byte(0, 255), len(0, 40);
  pelco_d::Frame q = pelco_d::QueryPartNumber(1);
  size_t total = 0;
  int accepted = 0;
  while (total < kStreamBytes) {
    Bytes b(static_cast<size_t>(len(rng)));
    for (auto& x : b) x = static_cast<uint8_t>(byte(rng));
    if (!b.empty() && byte(rng) < 128) b[0] = 0xFF;
    total += b.size();
    accepted += pelco_d::DecodeFrame(b).has_value();
    accepted += pelco_d::DecodeGeneralReply(b, q).has_value();
    accepted += pelco_d::DecodePartNumberReply(b, q).has_value();
    if (auto r = visca::ParseReply(b)) {
      ++accepted;
      (void)visca::DecodePanTiltPosition(*r);
      (void)visca::DecodeZoomPosition(*r);
      (void)visca::DecodeVersion(*r);
      (void)visca::DecodePanTiltMaxSpeed(*r);
    }
    // Datagrams: a mutated valid header half the time.
    if (b.size() >= 8 && byte(rng) < 128) {
      b[0] = 0x01;
      b[1] = 0x11;
      b[2] = 0;
      b[3] = static_cast<uint8_t>(b.size() - 8 + (byte(rng) < 32 ? 1 : 0));
    }
    if (auto ip = visca::DecodeIp(b)) {
      ++accepted;
      EXPECT_EQ(ip->payload.size() + 8, b.size());
    }
  }
  std::printf("one-shot decoders: %zu bytes, %d inputs accepted\n", total, accepted);
  SUCCEED();
}

}  // namespace
}  // namespace ptzcal::drivers
