// The default scene of the frame renderer: a procedural panorama at infinity with detail down to
// any footprint, so that a 1.7 deg field at 21000 px focal carries as many features as a 60 deg one,
// at a small and bounded memory cost (nothing is stored at start; tiles are made on demand).
//
// Content: a function of the direction d (a unit vector) alone, scale by scale ("octaves", each
// half the size of the one before, from about 34 deg down to about 0.1 arc second):
//   - shapes per octave: each cell of a 3D lattice of that size (shifted and rotated per octave
//     so the lattices do not line up) holds two balls or boxes, wholly inside the cell, each adding
//     a random signed contrast; their intersections with the unit sphere are discs or curved
//     rectangles. Contrasts add over octaves (mean zero), so every region gets detail at every
//     scale with no normalisation that would depend on the zoom; the grey is clamped to [0, 255];
//   - band-limited value noise per octave, so that no region is flat.
// The octaves are alike up to scale, so the view at any focal length shows statistically the same
// picture: the octaves finer than the pixel average out, the coarser ones are a smooth background. An octave is drawn exactly where it is well above the sample spacing, replaced by its
// expected mean where it is well below, and blended in between (no aliasing, a stable mean
// brightness across zoom).
//
// Sampling: the direction maps to equirectangular coordinates (longitude atan2(x, z), latitude
// asin(y), as the stored panorama of frame_renderer.h). Level l of a virtual mip pyramid is
// 64 * 2^l texels wide (l = 0 .. kNumLevels - 1) and evaluates the content at its texel centres
// band-limited to its texel size; trilinear sampling between the two levels around the footprint
// as for a stored texture. Texels are made in 64 x 64 tiles (with a one-texel apron, so bilinear
// sampling never crosses a tile) on first use and kept in a cache bounded by cache_bytes
// (least recently used tiles dropped first). Thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <list>
#include <memory>
#include <mutex>
#include <unordered_map>
#include <vector>

namespace ptzcal::calib::vision {

class ProceduralSky {
 public:
  static constexpr int kTileSize = 64;
  static constexpr int kNumLevels = 15;         // level 14 is 2^20 texels around (1.2 arc seconds)
  static constexpr int kCoarsestWidth = 64;     // texels around at level 0
  static constexpr size_t kDefaultCacheBytes = 16u << 20;

  explicit ProceduralSky(uint64_t seed, size_t cache_bytes = kDefaultCacheBytes);

  // Width in texels of the finest level; coordinates passed to Sample are in its texel units
  // (x in [0, FinestWidth()) around, y in [0, FinestWidth() / 2) from the top pole).
  static double FinestWidth() { return static_cast<double>(kCoarsestWidth) * (1 << (kNumLevels - 1)); }

  // Trilinear sampling at (x, y) for a footprint (both in finest-level texels). One Sampler per
  // thread and frame: it remembers the tiles it used last, so that the cache is locked once per
  // tile rather than once per sample.
  class Sampler {
   public:
    explicit Sampler(const ProceduralSky& sky) : sky_(sky) {}
    float Sample(double x, double y, double footprint);
    // n points at once, out[i] = Sample(x[i], y[i], footprint[i]) exactly: the mip levels of all
    // points first, then the texel reads, so that neither loop waits on the other's latencies.
    void SampleRow(int n, const double* x, const double* y, const double* footprint, float* out);

   private:
    struct TexelSpot {
      double tile_x, tile_y, offset;  // integral: the tile and the texel's index in it
      float ax, ay;
    };
    static TexelSpot Spot(double x, double y, double scale);
    float Bilinear(int level, const TexelSpot& spot);
    float SampleLevel(int level, double x, double y);
    const float* TexelsAt(int level, int tx, int ty);
    // The finer level (counted from the finest) and the weight of the coarser one, per point.
    std::vector<int> row_level_;
    std::vector<double> row_weight_;
    std::vector<TexelSpot> spots_;  // per point: on the finer level, then on the coarser
    std::vector<float> fine_, coarse_;  // per point: the values read on the two levels
    const ProceduralSky& sky_;
    // The tile used last on each level (neighbouring samples mostly share it).
    uint64_t memo_key_[kNumLevels] = {};
    std::shared_ptr<const std::vector<float>> memo_tile_[kNumLevels];
    const float* memo_data_[kNumLevels] = {};  // memo_tile_'s texels
  };

  // The content at a unit direction, band-limited to texel_rad (radians): what one texel of that
  // size shows. Exposed for tests.
  float Evaluate(double dx, double dy, double dz, double texel_rad) const;

  size_t CachedBytes() const;
  size_t cache_bytes_limit() const { return cache_bytes_; }

 private:
  // A tile's texels, (kTileSize + 2)^2 row-major with a one-texel apron all round.
  using Tile = std::vector<float>;
  static constexpr int kStride = kTileSize + 2;
  static uint64_t TileKey(int level, int tx, int ty) {
    return (static_cast<uint64_t>(level) << 48) | (static_cast<uint64_t>(ty) << 24) | static_cast<uint64_t>(tx);
  }
  std::shared_ptr<const Tile> GetTile(int level, int tx, int ty) const;
  std::shared_ptr<const Tile> MakeTile(int level, int tx, int ty) const;

  class Evaluator;
  uint64_t seed_;
  size_t cache_bytes_;
  struct Octave {
    double inv_cell;      // 1 / cell size (cells per unit of direction)
    double rot[9];        // rotation of the lattice
    double shift[3];      // offset of the lattice, in cells
    uint64_t key;
  };
  std::vector<Octave> octaves_;

  mutable std::mutex mutex_;
  using Key = uint64_t;
  struct Entry {
    std::shared_ptr<const Tile> tile;
    std::list<Key>::iterator lru;
  };
  mutable std::unordered_map<Key, Entry> cache_;
  mutable std::list<Key> lru_;  // front: most recent
  mutable size_t cached_bytes_ = 0;
};

}  // namespace ptzcal::calib::vision
