#include "calib/geometry/chaining.h"

#include <Eigen/Dense>
#include <algorithm>
#include <map>
#include <string>

#include "calib/geometry/homography.h"

namespace ptzcal::calib {
namespace {

// Undirected match counts between images, and Hartley's ordering built on them.
class Ordering {
 public:
  explicit Ordering(int n) : n_(n), counts_(n, std::vector<long>(n, 0)) {}
  void Add(int a, int b, long c) {
    counts_[a][b] += c;
    counts_[b][a] += c;
  }
  long Count(int a, int b) const { return counts_[a][b]; }
  int MostMatched() const {
    int best = 0;
    long best_total = -1;
    for (int i = 0; i < n_; ++i) {
      long total = 0;
      for (int j = 0; j < n_; ++j) total += counts_[i][j];
      if (total > best_total) {
        best_total = total;
        best = i;
      }
    }
    return best;
  }
  // The unplaced, not yet rejected image with the most matches with the placed ones (-1: none).
  int Next(const std::vector<char>& placed, const std::vector<char>& rejected, long* total) const {
    int best = -1;
    long best_total = -1;
    for (int j = 0; j < n_; ++j) {
      if (placed[j] || rejected[j]) continue;
      long t = 0;
      for (int k = 0; k < n_; ++k)
        if (placed[k]) t += counts_[j][k];
      if (t > best_total) {
        best_total = t;
        best = j;
      }
    }
    *total = best_total;
    return best;
  }
  // The placed image with the most matches with j.
  int StrongestPlaced(int j, const std::vector<char>& placed) const {
    int best = -1;
    long best_count = -1;
    for (int k = 0; k < n_; ++k)
      if (placed[k] && counts_[j][k] > best_count) {
        best_count = counts_[j][k];
        best = k;
      }
    return best;
  }

 private:
  int n_;
  std::vector<std::vector<long>> counts_;
};

template <typename Edge, typename IndexA, typename IndexB>
std::optional<Error> CheckIndices(int num_images, std::span<const Edge> edges, IndexA a_of,
                                  IndexB b_of, const ChainOptions& options) {
  if (num_images < 1)
    return Error{Errc::kInvalidArgument, "need at least one image, got " + std::to_string(num_images)};
  if (options.reference < -1 || options.reference >= num_images)
    return Error{Errc::kInvalidArgument,
                 "reference image " + std::to_string(options.reference) + " out of range"};
  for (size_t e = 0; e < edges.size(); ++e) {
    const int a = a_of(edges[e]), b = b_of(edges[e]);
    if (a < 0 || a >= num_images || b < 0 || b >= num_images)
      return Error{Errc::kInvalidArgument, "pair " + std::to_string(e) + " names image " +
                                               std::to_string(a < 0 || a >= num_images ? a : b) +
                                               ", out of range [0, " +
                                               std::to_string(num_images) + ")"};
    if (a == b)
      return Error{Errc::kInvalidArgument,
                   "pair " + std::to_string(e) + " pairs image " + std::to_string(a) + " with itself"};
  }
  return std::nullopt;
}

}  // namespace

Result<ChainResult> ChainTransforms(int num_images, std::span<const ImagePairMatches> matches,
                                    const ChainOptions& options) {
  if (auto e = CheckIndices(
          num_images, matches, [](const ImagePairMatches& m) { return m.image_a; },
          [](const ImagePairMatches& m) { return m.image_b; }, options))
    return std::unexpected(*e);
  Ordering ord(num_images);
  for (size_t e = 0; e < matches.size(); ++e) {
    for (const auto& p : matches[e].points)
      if (!p.allFinite())
        return MakeError(Errc::kNonFinite, "pair " + std::to_string(e) + " has a non-finite match");
    ord.Add(matches[e].image_a, matches[e].image_b, static_cast<long>(matches[e].points.size()));
  }

  ChainResult out;
  out.transforms.assign(num_images, std::nullopt);
  out.reference = options.reference >= 0 ? options.reference : ord.MostMatched();
  std::vector<char> placed(num_images, 0), rejected(num_images, 0);
  placed[out.reference] = 1;
  out.order.push_back(out.reference);
  ChainedTransform ref;
  ref.path = {out.reference};
  out.transforms[out.reference] = ref;
  // Inverse transforms of placed images, to carry their points back to the reference.
  std::vector<Eigen::Matrix3d> ref_from(num_images, Eigen::Matrix3d::Identity());

  for (;;) {
    long total = 0;
    const int j = ord.Next(placed, rejected, &total);
    if (j < 0) break;
    if (total < options.min_matches) {
      // Hartley's rule takes the best candidate; if even it has too few matches, so do the rest.
      for (int r = 0; r < num_images; ++r)
        if (!placed[r] && !rejected[r]) {
          rejected[r] = 1;
          out.unreachable.push_back(r);
          out.unreachable_reasons.push_back("fewer than " + std::to_string(options.min_matches) +
                                            " matches with the images already placed");
        }
      break;
    }
    std::vector<Eigen::Vector4d> pairs;  // (reference point, point in j)
    std::vector<int> linked;
    for (int k : out.order) {
      bool used = false;
      for (const auto& m : matches) {
        const bool forward = m.image_a == k && m.image_b == j;
        const bool backward = m.image_a == j && m.image_b == k;
        if (!forward && !backward) continue;
        for (const auto& p : m.points) {
          const Eigen::Vector2d uk = forward ? Eigen::Vector2d(p.head<2>()) : Eigen::Vector2d(p.tail<2>());
          const Eigen::Vector2d uj = forward ? Eigen::Vector2d(p.tail<2>()) : Eigen::Vector2d(p.head<2>());
          const Eigen::Vector3d x0 = ref_from[k] * uk.homogeneous();
          if (!(std::abs(x0.z()) > 1e-12 * x0.norm())) continue;  // maps to infinity in J_0
          pairs.emplace_back(x0.x() / x0.z(), x0.y() / x0.z(), uj.x(), uj.y());
          used = true;
        }
      }
      if (used) linked.push_back(k);
    }
    auto h = HomographyFromPoints(pairs);
    if (!h) {
      rejected[j] = 1;
      out.unreachable.push_back(j);
      out.unreachable_reasons.push_back(h.error().ToString());
      continue;
    }
    ChainedTransform t;
    t.h_from_ref = *h;
    t.linked_images = linked;
    t.path = out.transforms[ord.StrongestPlaced(j, placed)]->path;
    t.path.push_back(j);
    placed[j] = 1;
    out.order.push_back(j);
    ref_from[j] = h->inverse();
    t.num_matches = static_cast<int>(pairs.size());
    t.rms_transfer_px = RmsTransferError(*h, pairs);
    out.transforms[j] = std::move(t);
  }
  return out;
}

Result<ChainResult> ChainHomographies(int num_images, std::span<const PairwiseHomography> edges,
                                      const ChainOptions& options) {
  if (auto e = CheckIndices(
          num_images, edges, [](const PairwiseHomography& m) { return m.from; },
          [](const PairwiseHomography& m) { return m.to; }, options))
    return std::unexpected(*e);
  Ordering ord(num_images);
  // Best edge between each unordered pair, as to_from_from oriented from the smaller index.
  std::map<std::pair<int, int>, std::pair<Eigen::Matrix3d, int>> best;
  for (size_t e = 0; e < edges.size(); ++e) {
    auto h = NormalizeDeterminant(edges[e].to_from_from);
    if (!h)
      return MakeError(h.error().code,
                       "homography " + std::to_string(e) + ": " + h.error().message);
    const int w = std::max(edges[e].num_matches, 1);
    ord.Add(edges[e].from, edges[e].to, w);
    const bool fwd = edges[e].from < edges[e].to;
    const std::pair<int, int> key(std::min(edges[e].from, edges[e].to),
                                  std::max(edges[e].from, edges[e].to));
    const Eigen::Matrix3d hi = fwd ? *h : Eigen::Matrix3d(h->inverse());
    auto it = best.find(key);
    if (it == best.end() || it->second.second < w) best[key] = {hi, w};
  }
  auto edge = [&](int to, int from) -> Eigen::Matrix3d {  // x_to ~ E x_from
    const auto& [h, w] = best.at({std::min(to, from), std::max(to, from)});
    return from < to ? h : Eigen::Matrix3d(h.inverse());
  };

  ChainResult out;
  out.transforms.assign(num_images, std::nullopt);
  out.reference = options.reference >= 0 ? options.reference : ord.MostMatched();
  std::vector<char> placed(num_images, 0), rejected(num_images, 0);
  placed[out.reference] = 1;
  out.order.push_back(out.reference);
  ChainedTransform ref;
  ref.path = {out.reference};
  out.transforms[out.reference] = ref;
  for (;;) {
    long total = 0;
    const int j = ord.Next(placed, rejected, &total);
    if (j < 0) break;
    if (total <= 0) {
      for (int r = 0; r < num_images; ++r)
        if (!placed[r] && !rejected[r]) {
          rejected[r] = 1;
          out.unreachable.push_back(r);
          out.unreachable_reasons.push_back("no homography links it to the placed images");
        }
      break;
    }
    const int k = ord.StrongestPlaced(j, placed);
    ChainedTransform t;
    auto h = NormalizeDeterminant(edge(j, k) * out.transforms[k]->h_from_ref);
    if (!h) return std::unexpected(h.error());
    t.h_from_ref = *h;
    t.linked_images = {k};
    t.path = out.transforms[k]->path;
    t.path.push_back(j);
    t.num_matches = static_cast<int>(ord.Count(j, k));
    placed[j] = 1;
    out.order.push_back(j);
    out.transforms[j] = std::move(t);
  }
  return out;
}

}  // namespace ptzcal::calib
