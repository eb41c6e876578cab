#include "calib/vision/procedural_sky.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "calib/vision/render_math.h"

namespace ptzcal::calib::vision {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr int kNumOctaves = 15;
constexpr double kCoarsestCellRad = 0.6;   // octave 0's lattice cell, about 34 deg
constexpr int kShapesPerCell = 2;          // each wholly inside the cell; they may overlap
constexpr double kShapeContrast = 70.0;    // a shape adds U(-70, 70) grey levels
constexpr double kNoiseAmplitude = 12.0;   // value noise per octave, grey levels (peak)
// An octave is drawn in full from 5 texels per cell, faded out to nothing at 2.5 (where its
// shapes, 0.08 .. 0.45 cells across, approach the texel and its noise the Nyquist limit).
constexpr double kFullTexelsPerCell = 5.0;
constexpr double kNoTexelsPerCell = 2.5;

uint64_t Mix64(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

uint64_t HashCell(uint64_t key, int64_t ix, int64_t iy, int64_t iz) {
  return Mix64(key ^ (static_cast<uint64_t>(ix) * 0x9E3779B97F4A7C15ULL) ^
               (static_cast<uint64_t>(iy) * 0xC2B2AE3D27D4EB4FULL) ^ (static_cast<uint64_t>(iz) * 0x165667B19E3779F9ULL));
}

// Uniform in [0, 1) from 53 bits.
double Unit(uint64_t h) { return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0); }

double SmoothStep(double t) { return t * t * (3.0 - 2.0 * t); }

// The shape of one lattice cell, from the cell's hash: a ball or a box turned about one lattice
// axis, wholly inside the cell (so no neighbour needs looking at), and the grey it adds. Also the
// cell's eight value-noise corners. Made once per cell and reused while the texels stay in it.
struct Shape {
  bool ball = true;
  double cx = 0, cy = 0, cz = 0;  // centre, cell units from the cell's corner
  double r = 0;                   // ball radius
  double ex = 0, ey = 0, ez = 0;  // box half extents
  int axis = 0;
  double c = 1, s = 0;            // box rotation about `axis`
  // The same rotation as a matrix whose products reproduce the rotation about `axis` bit for bit
  // (its zeros and ones add and multiply exactly), so the distance needs no branch on the axis.
  double m[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  double bound = 0;               // radius of a ball about the centre holding the whole shape
  double contrast = 0;            // grey levels added inside
};

struct CellShape {
  Shape shape[kShapesPerCell];
  double corner[8] = {};          // value noise at the cell's corners, in [0, 1)
};

void MakeShape(uint64_t h, Shape* cs) {
  const uint64_t h1 = Mix64(h + 1), h2 = Mix64(h + 2), h3 = Mix64(h + 3), h4 = Mix64(h + 4);
  cs->contrast = kShapeContrast * (2.0 * Unit(Mix64(h + 9)) - 1.0);
  cs->ball = (h & 1) == 0;
  if (cs->ball) {
    cs->r = 0.15 + 0.30 * Unit(h1);
    cs->cx = cs->r + (1.0 - 2.0 * cs->r) * Unit(h2);
    cs->cy = cs->r + (1.0 - 2.0 * cs->r) * Unit(h3);
    cs->cz = cs->r + (1.0 - 2.0 * cs->r) * Unit(h4);
  } else {
    // Half extents in [0.08, 0.3], centred so that the circumscribed ball stays in the cell.
    cs->ex = 0.08 + 0.22 * Unit(h1);
    cs->ey = 0.08 + 0.22 * Unit(h2);
    cs->ez = 0.08 + 0.22 * Unit(h3);
    const double m = std::min(std::sqrt(cs->ex * cs->ex + cs->ey * cs->ey + cs->ez * cs->ez), 0.5);
    cs->cx = m + (1.0 - 2.0 * m) * Unit(h4);
    cs->cy = m + (1.0 - 2.0 * m) * Unit(Mix64(h + 5));
    cs->cz = m + (1.0 - 2.0 * m) * Unit(Mix64(h + 6));
    const double a = Unit(Mix64(h + 7)) * kPi;
    cs->c = std::cos(a);
    cs->s = std::sin(a);
    cs->axis = static_cast<int>(Mix64(h + 8) % 3);
    const double c = cs->c, sn = cs->s;
    switch (cs->axis) {
      case 0: { const double m[9] = {1, 0, 0, 0, c, -sn, 0, sn, c}; std::copy(m, m + 9, cs->m); break; }
      case 1: { const double m[9] = {c, 0, sn, 0, 1, 0, -sn, 0, c}; std::copy(m, m + 9, cs->m); break; }
      default: { const double m[9] = {c, -sn, 0, sn, c, 0, 0, 0, 1}; std::copy(m, m + 9, cs->m); break; }
    }
  }
  // The box's corners are sqrt(ex^2 + ey^2 + ez^2) from its centre.
  cs->bound = cs->ball ? cs->r : std::sqrt(cs->ex * cs->ex + cs->ey * cs->ey + cs->ez * cs->ez);
}

void MakeCellShape(uint64_t key, int64_t ix, int64_t iy, int64_t iz, CellShape* cs) {
  const uint64_t h = HashCell(key, ix, iy, iz);
  for (int i = 0; i < kShapesPerCell; ++i) MakeShape(Mix64(h + 100 * static_cast<uint64_t>(i)), &cs->shape[i]);
  for (int c = 0; c < 8; ++c)
    cs->corner[c] = Unit(HashCell(key ^ 0xA5A5A5A5ULL, ix + (c & 1), iy + ((c >> 1) & 1), iz + (c >> 2)));
}

// Signed distance (cell units) from p (relative to the cell's corner) to the cell's shape.
double ShapeDistance(const Shape& cs, double px, double py, double pz) {
  double x = px - cs.cx, y = py - cs.cy, z = pz - cs.cz;
  if (cs.ball) return std::sqrt(x * x + y * y + z * z) - cs.r;
  const double* m = cs.m;
  const double rx = m[0] * x + m[1] * y + m[2] * z;
  const double ry = m[3] * x + m[4] * y + m[5] * z;
  const double rz = m[6] * x + m[7] * y + m[8] * z;
  const double qx = std::abs(rx) - cs.ex, qy = std::abs(ry) - cs.ey, qz = std::abs(rz) - cs.ez;
  const double ox = std::max(qx, 0.0), oy = std::max(qy, 0.0), oz = std::max(qz, 0.0);
  return std::sqrt(ox * ox + oy * oy + oz * oz) + std::min(std::max(qx, std::max(qy, qz)), 0.0);
}

// What a shape adds at p: its contrast, its edge smoothed over one texel (a box filter of the
// texel's width, half_texel = 0.5 / texels_per_cell). Points farther from the centre than the
// shape's bound plus half a texel get exactly nothing, which is most points: known without the
// distance (the margin covers the distance's rounding, so the result is the same either way).
double ShapeContribution(const Shape& cs, double px, double py, double pz, double texels_per_cell, double reach2) {
  const double x = px - cs.cx, y = py - cs.cy, z = pz - cs.cz;
  if (x * x + y * y + z * z > reach2) return 0.0;
  return cs.contrast * std::clamp(0.5 - ShapeDistance(cs, px, py, pz) * texels_per_cell, 0.0, 1.0);
}

inline int64_t FloorToInt64(double v) {
  const auto i = static_cast<int64_t>(v);
  return i - (v < static_cast<double>(i) ? 1 : 0);
}
// floor(v) for |v| < 2^51 in double arithmetic alone (so that a loop of it vectorises): adding and
// subtracting 1.5 * 2^52 rounds to the nearest integer (the default rounding mode), then one step
// down where that went up.
inline double FloorSmall(double v) {
  constexpr double kRound = 6755399441055744.0;  // 1.5 * 2^52
  const double r = (v + kRound) - kRound;
  return r > v ? r - 1.0 : r;
}

}  // namespace

ProceduralSky::ProceduralSky(uint64_t seed, size_t cache_bytes) : seed_(seed), cache_bytes_(cache_bytes) {
  for (int k = 0; k < kNumOctaves; ++k) {
    Octave o;
    o.key = Mix64(seed * 0x9E3779B97F4A7C15ULL + static_cast<uint64_t>(k) + 0x51CE);
    o.inv_cell = std::ldexp(1.0 / kCoarsestCellRad, k);
    // A uniformly random rotation (a normalised Gaussian quaternion) and shift per octave, so that
    // no two lattices share planes.
    double q[4];
    for (int i = 0; i < 4; ++i) {
      const double u1 = std::max(Unit(Mix64(o.key + 10 + 2 * i)), 1e-300), u2 = Unit(Mix64(o.key + 11 + 2 * i));
      q[i] = std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
    }
    const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    const double w = q[0] / n, x = q[1] / n, y = q[2] / n, z = q[3] / n;
    const double r[9] = {1 - 2 * (y * y + z * z), 2 * (x * y - w * z),     2 * (x * z + w * y),
                         2 * (x * y + w * z),     1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                         2 * (x * z - w * y),     2 * (y * z + w * x),     1 - 2 * (x * x + y * y)};
    std::copy(r, r + 9, o.rot);
    for (int i = 0; i < 3; ++i) o.shift[i] = 1000.0 * Unit(Mix64(o.key + 20 + i));
    octaves_.push_back(o);
  }
}

// Evaluates the content texel after texel at one texel size, remembering the cells each octave
// used last (64, direct-mapped on the cell index): neighbouring texels mostly share the cells of
// all but the finest octaves, and the next row of a tile revisits the cells of the row before.
class ProceduralSky::Evaluator {
  struct Level {
    double texels_per_cell = 0, weight = 0, half_texel = 0;
  };

 public:
  Evaluator(const ProceduralSky& sky, double texel_rad) : sky_(sky) {
    for (size_t k = 0; k < sky_.octaves_.size(); ++k) {
      const Octave& o = sky_.octaves_[k];
      const double texels_per_cell = 1.0 / (o.inv_cell * texel_rad);
      if (texels_per_cell <= kNoTexelsPerCell) break;  // this and every finer octave average out
      Level& l = levels_[num_levels_++];
      l.texels_per_cell = texels_per_cell;
      l.weight = std::min(1.0, (texels_per_cell - kNoTexelsPerCell) / (kFullTexelsPerCell - kNoTexelsPerCell));
      l.half_texel = 0.5 / texels_per_cell;
    }
  }

  float operator()(double dx, double dy, double dz) {
    double v = 128.0;
    for (int k = 0; k < num_levels_; ++k) {
      const Octave& o = sky_.octaves_[static_cast<size_t>(k)];
      const Level& l = levels_[k];
      const double* r = o.rot;
      const double px = (r[0] * dx + r[1] * dy + r[2] * dz) * o.inv_cell + o.shift[0];
      const double py = (r[3] * dx + r[4] * dy + r[5] * dz) * o.inv_cell + o.shift[1];
      const double pz = (r[6] * dx + r[7] * dy + r[8] * dz) * o.inv_cell + o.shift[2];
      const int64_t ix = FloorToInt64(px), iy = FloorToInt64(py), iz = FloorToInt64(pz);
      const CellShape& cs = Cell(k, o.key, ix, iy, iz);
      const double ux = px - static_cast<double>(ix), uy = py - static_cast<double>(iy), uz = pz - static_cast<double>(iz);
      double shapes = 0.0;
      for (const Shape& sh : cs.shape) {
        const double reach = sh.bound + l.half_texel;
        shapes += ShapeContribution(sh, ux, uy, uz, l.texels_per_cell, reach * reach * (1.0 + 1e-9));
      }
      // Value noise from the cell's corners.
      const double sx = SmoothStep(ux), sy = SmoothStep(uy), sz = SmoothStep(uz);
      const double* c = cs.corner;
      const double x00 = c[0] + sx * (c[1] - c[0]), x10 = c[2] + sx * (c[3] - c[2]);
      const double x01 = c[4] + sx * (c[5] - c[4]), x11 = c[6] + sx * (c[7] - c[6]);
      const double y0 = x00 + sy * (x10 - x00), y1 = x01 + sy * (x11 - x01);
      v += l.weight * (shapes + kNoiseAmplitude * (2.0 * (y0 + sz * (y1 - y0)) - 1.0));
    }
    return static_cast<float>(std::clamp(v, 0.0, 255.0));
  }

  // The texels of one tile row: n directions (dx[i], dy, dz[i]), n <= kStride, each texel equal
  // bit for bit to operator() at that direction (same operations in the same order), octave by
  // octave over the row instead: the row's points are in one cell of an octave over runs of
  // texels (the whole row for the coarse octaves), and a run is one loop without branches over
  // constants of its cell, which vectorises. A shape's contribution is computed in full at every
  // texel of the run (exactly zero beyond its reach, as the skip in operator() assumes).
  PTZCAL_RENDER_ROW_LOOP void Row(int n, const double* dx, double dy, const double* dz, float* out) {
    for (int i = 0; i < n; ++i) v_[i] = 128.0;
    for (int k = 0; k < num_levels_; ++k) {
      const Octave& o = sky_.octaves_[static_cast<size_t>(k)];
      const Level& l = levels_[k];
      const double* r = o.rot;
      for (int i = 0; i < n; ++i) {
        const double px = (r[0] * dx[i] + r[1] * dy + r[2] * dz[i]) * o.inv_cell + o.shift[0];
        const double py = (r[3] * dx[i] + r[4] * dy + r[5] * dz[i]) * o.inv_cell + o.shift[1];
        const double pz = (r[6] * dx[i] + r[7] * dy + r[8] * dz[i]) * o.inv_cell + o.shift[2];
        // |p| < 2^31: inv_cell * |d| is at most 2^14 / 0.6 and the shift below 1000.
        const double fx = FloorSmall(px), fy = FloorSmall(py), fz = FloorSmall(pz);
        ix_[i] = fx;
        iy_[i] = fy;
        iz_[i] = fz;
        ux_[i] = px - fx;
        uy_[i] = py - fy;
        uz_[i] = pz - fz;
      }
      for (int a = 0; a < n;) {
        int b = a + 1;
        while (b < n && ix_[b] == ix_[a] && iy_[b] == iy_[a] && iz_[b] == iz_[a]) ++b;
        const CellShape& cs = Cell(k, o.key, static_cast<int64_t>(ix_[a]), static_cast<int64_t>(iy_[a]),
                                   static_cast<int64_t>(iz_[a]));
        RunOfCell(cs, l, a, b);
        a = b;
      }
    }
    for (int i = 0; i < n; ++i) out[i] = static_cast<float>(std::clamp(v_[i], 0.0, 255.0));
  }

 private:
  static constexpr int kCellsKept = 64;  // per octave, direct-mapped on the cell index
  static constexpr int kRow = kStride;

  // Texels a..b of the row, all in the cell `cs` of one octave.
  void RunOfCell(const CellShape& cs, const Level& l, int a, int b) {
    const double tpc = l.texels_per_cell;
    for (int i = a; i < b; ++i) shapes_[i] = 0.0;
    for (const Shape& sh : cs.shape) {
      const double cx = sh.cx, cy = sh.cy, cz = sh.cz, contrast = sh.contrast;
      if (sh.ball) {
        const double rad = sh.r;
        for (int i = a; i < b; ++i) {
          const double x = ux_[i] - cx, y = uy_[i] - cy, z = uz_[i] - cz;
          const double d = std::sqrt(x * x + y * y + z * z) - rad;
          shapes_[i] += contrast * std::clamp(0.5 - d * tpc, 0.0, 1.0);
        }
      } else {
        const double* m = sh.m;
        const double ex = sh.ex, ey = sh.ey, ez = sh.ez;
        for (int i = a; i < b; ++i) {
          const double x = ux_[i] - cx, y = uy_[i] - cy, z = uz_[i] - cz;
          const double rx = m[0] * x + m[1] * y + m[2] * z;
          const double ry = m[3] * x + m[4] * y + m[5] * z;
          const double rz = m[6] * x + m[7] * y + m[8] * z;
          const double qx = std::abs(rx) - ex, qy = std::abs(ry) - ey, qz = std::abs(rz) - ez;
          const double ox = std::max(qx, 0.0), oy = std::max(qy, 0.0), oz = std::max(qz, 0.0);
          const double d = std::sqrt(ox * ox + oy * oy + oz * oz) + std::min(std::max(qx, std::max(qy, qz)), 0.0);
          shapes_[i] += contrast * std::clamp(0.5 - d * tpc, 0.0, 1.0);
        }
      }
    }
    const double* c = cs.corner;
    const double weight = l.weight;
    for (int i = a; i < b; ++i) {
      const double sx = SmoothStep(ux_[i]), sy = SmoothStep(uy_[i]), sz = SmoothStep(uz_[i]);
      const double x00 = c[0] + sx * (c[1] - c[0]), x10 = c[2] + sx * (c[3] - c[2]);
      const double x01 = c[4] + sx * (c[5] - c[4]), x11 = c[6] + sx * (c[7] - c[6]);
      const double y0 = x00 + sy * (x10 - x00), y1 = x01 + sy * (x11 - x01);
      v_[i] += weight * (shapes_[i] + kNoiseAmplitude * (2.0 * (y0 + sz * (y1 - y0)) - 1.0));
    }
  }

  struct Memo {
    bool valid = false;
    int64_t ix = 0, iy = 0, iz = 0;
    CellShape shape;
  };

  const CellShape& Cell(int k, uint64_t key, int64_t ix, int64_t iy, int64_t iz) {
    if (!kept_[k]) kept_[k] = std::make_unique<Memo[]>(kCellsKept);
    Memo& m = kept_[k][static_cast<size_t>((ix * 7 + iy * 13 + iz * 31) & (kCellsKept - 1))];
    if (!m.valid || m.ix != ix || m.iy != iy || m.iz != iz) {
      MakeCellShape(key, ix, iy, iz, &m.shape);
      m.valid = true;
      m.ix = ix;
      m.iy = iy;
      m.iz = iz;
    }
    return m.shape;
  }

  const ProceduralSky& sky_;
  int num_levels_ = 0;
  Level levels_[kNumOctaves];
  // Row() state, one entry per texel of the row.
  double v_[kRow], shapes_[kRow], ux_[kRow], uy_[kRow], uz_[kRow];
  double ix_[kRow], iy_[kRow], iz_[kRow];  // the cell, as integral doubles
  std::unique_ptr<Memo[]> kept_[kNumOctaves];
};

float ProceduralSky::Evaluate(double dx, double dy, double dz, double texel_rad) const {
  Evaluator e(*this, texel_rad);
  return e(dx, dy, dz);
}

std::shared_ptr<const ProceduralSky::Tile> ProceduralSky::MakeTile(int level, int tx, int ty) const {
  auto tile = std::make_shared<Tile>(static_cast<size_t>(kStride * kStride));
  const int width = kCoarsestWidth << level;
  const int height = width / 2;
  const double texel_rad = 2.0 * kPi / width;
  Evaluator evaluate(*this, texel_rad);
  // The longitudes of the tile's columns, apron included, are the same on every row.
  double sin_lon[kStride], cos_lon[kStride];
  for (int i = -1; i <= kTileSize; ++i) {
    const int gi = ((tx * kTileSize + i) % width + width) % width;
    const double lon = (gi + 0.5) / width * 2.0 * kPi - kPi;
    sin_lon[i + 1] = std::sin(lon);
    cos_lon[i + 1] = std::cos(lon);
  }
  for (int j = -1; j <= kTileSize; ++j) {
    const int gj = std::clamp(ty * kTileSize + j, 0, height - 1);
    const double lat = (gj + 0.5) / height * kPi - 0.5 * kPi;
    const double cl = std::cos(lat), sl = std::sin(lat);
    double dx[kStride], dz[kStride];
    for (int i = 0; i < kStride; ++i) {
      dx[i] = cl * sin_lon[i];
      dz[i] = cl * cos_lon[i];
    }
    evaluate.Row(kStride, dx, sl, dz, tile->data() + static_cast<size_t>((j + 1) * kStride));
  }
  return tile;
}

std::shared_ptr<const ProceduralSky::Tile> ProceduralSky::GetTile(int level, int tx, int ty) const {
  const Key key = TileKey(level, tx, ty);
  {
    std::lock_guard lock(mutex_);
    auto it = cache_.find(key);
    if (it != cache_.end()) {
      lru_.splice(lru_.begin(), lru_, it->second.lru);
      return it->second.tile;
    }
  }
  // Made outside the lock: two threads may make the same tile, and the second one is dropped.
  std::shared_ptr<const Tile> tile = MakeTile(level, tx, ty);
  const size_t bytes = tile->size() * sizeof(float);
  std::lock_guard lock(mutex_);
  auto it = cache_.find(key);
  if (it != cache_.end()) return it->second.tile;
  while (!lru_.empty() && cached_bytes_ + bytes > cache_bytes_) {
    cache_.erase(lru_.back());
    lru_.pop_back();
    cached_bytes_ -= bytes;
  }
  lru_.push_front(key);
  cache_.emplace(key, Entry{tile, lru_.begin()});
  cached_bytes_ += bytes;
  return tile;
}

size_t ProceduralSky::CachedBytes() const {
  std::lock_guard lock(mutex_);
  return cached_bytes_;
}

const float* ProceduralSky::Sampler::TexelsAt(int level, int tx, int ty) {
  const uint64_t key = TileKey(level, tx, ty);
  if (memo_key_[level] != key || memo_data_[level] == nullptr) {
    memo_tile_[level] = sky_.GetTile(level, tx, ty);
    memo_key_[level] = key;
    memo_data_[level] = memo_tile_[level]->data();
  }
  return memo_data_[level];
}

namespace {
// floor for |v| < 2^31, without the libm call or the long sequence std::floor compiles to on
// x86-64 without SSE4.1.
inline int FloorToInt(double v) {
  const int i = static_cast<int>(v);
  return i - (v < static_cast<double>(i) ? 1 : 0);
}
}  // namespace

inline float ProceduralSky::Sampler::SampleLevel(int level, double x, double y) {
  const int width = kCoarsestWidth << level;
  const int height = width >> 1;
  const double scale = render_math::Exp2Int(level - (kNumLevels - 1));
  const double xs = x * scale - 0.5;
  const double ys = y * scale - 0.5;
  int i0 = FloorToInt(xs);
  int j0 = FloorToInt(ys);
  const double ax = xs - i0;
  double ay = ys - j0;
  if (i0 < 0) i0 += width;  // x is within one texel of [0, width) here
  else if (i0 >= width) i0 -= width;
  // Beyond the first and last rows the texture is clamped (the apron holds the clamped rows).
  if (j0 < 0) {
    j0 = 0;
    ay = 0.0;
  } else if (j0 >= height - 1) {
    j0 = height - 1;
    ay = 0.0;
  }
  const int tx = i0 / kTileSize, ty = j0 / kTileSize;
  const float* r0 = TexelsAt(level, tx, ty) + ((j0 - ty * kTileSize + 1) * kStride + (i0 - tx * kTileSize + 1));
  const float* r1 = r0 + kStride;
  const float top = r0[0] + static_cast<float>(ax) * (r0[1] - r0[0]);
  const float bottom = r1[0] + static_cast<float>(ax) * (r1[1] - r1[0]);
  return top + static_cast<float>(ay) * (bottom - top);
}

namespace {
constexpr int kFinest = ProceduralSky::kNumLevels - 1;

// The level below the footprint (counted from the finest) and the weight of the one above.
inline void LevelOf(double footprint, int* l0, double* t) {
  if (!(footprint > 1.0)) {
    *l0 = 0;
    *t = 0.0;
    return;
  }
  const double lod = std::min(render_math::Log2(footprint), static_cast<double>(kFinest));
  *l0 = static_cast<int>(lod);  // lod > 0
  *t = lod - *l0;
}
}  // namespace

float ProceduralSky::Sampler::Sample(double x, double y, double footprint) {
  int l0;
  double t;
  LevelOf(footprint, &l0, &t);
  const float a = SampleLevel(kFinest - l0, x, y);
  if (l0 >= kFinest || t <= 0.0) return a;
  const float b = SampleLevel(kFinest - l0 - 1, x, y);
  return static_cast<float>((1.0 - t) * a + t * b);
}

// Where one point falls on one level, as SampleLevel finds it: the texel (column wrapped, row
// clamped) and the bilinear weights, in double arithmetic without branches, so that a loop over
// a row of points vectorises.
inline ProceduralSky::Sampler::TexelSpot ProceduralSky::Sampler::Spot(double x, double y, double scale) {
  const double width = FinestWidth() * scale;  // both powers of two: exact
  const double height = 0.5 * width;
  const double xs = x * scale - 0.5;
  const double ys = y * scale - 0.5;
  double col = FloorSmall(xs);
  double row = FloorSmall(ys);
  const double ax = xs - col;
  double ay = ys - row;
  col = col < 0.0 ? col + width : col;  // x is within one texel of [0, width) here
  col = col >= width ? col - width : col;
  ay = row < 0.0 || row >= height - 1.0 ? 0.0 : ay;
  row = row < 0.0 ? 0.0 : row;
  row = row >= height - 1.0 ? height - 1.0 : row;
  // The tile and the texel's place in it (apron included), all integral and exact in double.
  constexpr double kInvTile = 1.0 / kTileSize;
  const double tile_x = FloorSmall(col * kInvTile), tile_y = FloorSmall(row * kInvTile);
  const double offset = (row - tile_y * kTileSize + 1.0) * kStride + (col - tile_x * kTileSize + 1.0);
  return {tile_x, tile_y, offset, static_cast<float>(ax), static_cast<float>(ay)};
}

// SampleLevel's bilinear read at a spot found by Spot.
inline float ProceduralSky::Sampler::Bilinear(int level, const TexelSpot& spot) {
  const float* r0 = TexelsAt(level, static_cast<int>(spot.tile_x), static_cast<int>(spot.tile_y)) +
                    static_cast<int>(spot.offset);
  const float* r1 = r0 + kStride;
  const float top = r0[0] + spot.ax * (r0[1] - r0[0]);
  const float bottom = r1[0] + spot.ax * (r1[1] - r1[0]);
  return top + spot.ay * (bottom - top);
}

PTZCAL_RENDER_ROW_LOOP void ProceduralSky::Sampler::SampleRow(int n, const double* x, const double* y, const double* footprint,
                                                                 float* out) {
  if (n <= 0) return;
  const size_t count = static_cast<size_t>(n);
  row_level_.resize(count);
  row_weight_.resize(count);
  spots_.resize(2 * count);
  for (size_t i = 0; i < count; ++i) LevelOf(footprint[i], &row_level_[i], &row_weight_[i]);
  // Where each point falls on its two levels: kFinest - l0 and the next coarser one (for the
  // coarsest level l0 = kFinest the second is never read).
  for (size_t i = 0; i < count; ++i) {
    const double scale = render_math::Exp2Int(-row_level_[i]);
    spots_[2 * i] = Spot(x[i], y[i], scale);
    spots_[2 * i + 1] = Spot(x[i], y[i], 0.5 * scale);
  }
  // The reads, one level at a time (each loop mostly stays in one tile), then the blend. Where
  // the coarser level is not read (t = 0, always so at l0 = kFinest since lod <= kFinest) b = a,
  // and the blend gives a exactly, as Sample's early return does.
  fine_.resize(count);
  coarse_.resize(count);
  for (size_t i = 0; i < count; ++i) fine_[i] = Bilinear(kFinest - row_level_[i], spots_[2 * i]);
  for (size_t i = 0; i < count; ++i)
    coarse_[i] = row_weight_[i] > 0.0 ? Bilinear(kFinest - row_level_[i] - 1, spots_[2 * i + 1]) : fine_[i];
  for (size_t i = 0; i < count; ++i) {
    const double t = row_weight_[i];
    out[i] = static_cast<float>((1.0 - t) * fine_[i] + t * coarse_[i]);
  }
}

}  // namespace ptzcal::calib::vision
