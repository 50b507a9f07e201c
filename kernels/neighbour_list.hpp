#pragma once
// Verlet neighbour list over a hierarchical periodic cell grid (Ogarko & Luding 2012;
// docs/engine.md, "Neighbour search").
//
// Spheres are binned by radius into levels of factor-2 bands; each level has its own periodic
// cell grid with cells at least as large as its largest pair cutoff. A pair (i, j) is found
// once: within a level from the lower index (j > i); between levels p < q from whichever side
// costs less, the spheres of p searching q's grid (2–3 cells per dimension around a ball of
// about one large radius) or those of q searching p's finer grid (many cells, in a box that
// hugs the large sphere), visiting only the cells within R_i + R_max + skin of the searching
// sphere. So a size ratio of 1000 costs ~10 levels, not 10^9 cells.
//
// Storage is a compressed half list: the neighbours of i are neighbour[offset[i] .. offset[i+1]),
// each pair once, in the row of the lower index (the smaller sphere's level, or i < j within
// a level), whichever side found it; a row lists its levels in ascending order, a level's
// pairs found from the larger side in ascending index. The pair cutoff is σ_ij + skin_pq
// with σ_ij = R_i + R_j and a skin per pair of levels p ≤ q, starting at 2κ·R_min,p: a skin
// tied to the smaller sphere keeps a large sphere's list to the small spheres near its
// surface. When a list lasts fewer than 8 steps, every pair of levels that used half its skin
// widens it to what 8 steps at the speed seen need (at least doubling), up to a cap set by
// list length: the larger level's own skin, 2× the smaller's (8× for levels of < 5 % volume),
// or for a sparse level the skin that adds at most 0.25 entries per sphere. Skins shrink back
// once rebuilds are rare.
//
// Rebuild rule: a pair of levels p ≤ q can have missed a contact only once
// D_p + D_q + S + Δscale·(r_max,p + r_max,q) ≥ scale_b·skin_pq, with D the largest displacement
// in a level since each sphere's reference position, Δscale the radius growth since the build,
// and S = max(S_p, S_q) the slack of partial updates (0 after a full build).
//
// Partial updates (update_movers, with a mover share > 0; the protocol's default is 0.25): at a
// trip, the movers, the few spheres that moved more than a share of their level's smallest
// skin, search again alone in grids re-binned at the current positions; their pairs are
// replaced in the rows and their reference positions reset. A pair was last looked at when
// the later of its two reference positions was set; the other sphere was then a non-mover,
// within S_p of its own reference, so since then the pair has moved apart by at most
// d_i + d_j + S. S_p is the largest
// displacement a non-mover of level p had at a partial update since the full build. Updates
// run only at a scale at least the build's, so that the growth term counted from the build
// covers every pair looked at since.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "kernels/parallel.hpp"
#include "kernels/sphere_state.hpp"

namespace resos::kernels {

struct GridLevel {
  std::size_t begin = 0, end = 0;       // sphere index range (spheres are stored level by level)
  double r_min = 0, r_max = 0;          // caller radii bounds in this level
  double radius_cubed = 0;              // Σ r³ of the level (caller units): its volume is 4π/3·scale³ of it
  int cells = 1;                        // cells per dimension
  std::vector<std::int32_t> cell_start; // cells³ + 1 offsets into `members`
  std::vector<std::int32_t> members;    // sphere indices sorted by cell
};

// Bins the spheres of one level into its periodic cell grid, cells ≥ 2·R_max + max_skin (the
// same members, in the same order, on any number of threads).
void bin_level(const SphereState& s, GridLevel& level, double scale, double max_skin, int threads = 1);

// Orders the spheres of each level by cell of a grid of cells ≥ 2·R_max,q·(1 + κ) (cache
// locality of the pair loops) and permutes all arrays; levels stay contiguous index ranges.
void spatial_order(SphereState& s, const std::vector<GridLevel>& levels, double scale, double kappa);

// Levels for radii already sorted ascending into factor-2 bands (empty bands dropped); radii
// out of order throw std::invalid_argument.
std::vector<GridLevel> make_levels(const std::vector<double>& sorted_radius);

class NeighbourList {
 public:
  explicit NeighbourList(double skin_factor = 0.2) : kappa_(skin_factor) {}

  void build(const SphereState& s, std::vector<GridLevel>& levels, int threads);
  // True when some pair of levels may have a contact the list misses, given the largest
  // displacement since the build in each level (`displacement[q]`, unit-cube lengths).
  // Called once per minimiser step.
  bool needs_rebuild(const std::vector<double>& displacement, double scale, const std::vector<GridLevel>& levels);
  // After a trip: the movers search again (header) and true, or false with nothing changed
  // when a full build is due instead (off, too many movers, or a list that would trip again
  // at once).
  bool update_movers(const SphereState& s, std::vector<GridLevel>& levels, int threads);
  // A sphere is a mover when it moved more than `share` of its level's smallest skin; 0: off.
  void set_mover_share(double share) { mover_share_ = share; }
  long updates() const { return updates_; }
  // Positions at the last build, in single precision (12 bytes per sphere less at 10^6 spheres):
  // a displacement measured against them is short by at most ref_error, which needs_rebuild adds.
  const std::vector<float>& x_ref() const { return x_ref_; }
  const std::vector<float>& y_ref() const { return y_ref_; }
  const std::vector<float>& z_ref() const { return z_ref_; }
  // |x − float(x)| ≤ 2^-25 per coordinate in [0, 1): √3·2^-25 < 2^-24 for a displacement.
  static constexpr double ref_error = 0x1p-24;
  bool built_for(std::size_t n) const { return offset_.size() == n + 1; }
  // Forces a rebuild at the next use (after the spheres were reordered) and frees the list and
  // the build's scratch: the reordering's copies then reuse that memory instead of adding to
  // it (at a reorder the list is the largest thing held after the state).
  void invalidate();

  std::size_t count(std::size_t i) const { return offset_[i + 1] - offset_[i]; }
  std::size_t begin(std::size_t i) const { return offset_[i]; }
  std::size_t end(std::size_t i) const { return offset_[i + 1]; }
  const std::int32_t* neighbours() const { return neighbour_.data(); }
  // Sphere i owns entries [begin(i), end(i)): pair k is (i, neighbours()[k]). No owner array
  // is stored (4 bytes per pair, ~23 per sphere); kernels recover owners from the offsets.
  std::size_t pairs() const { return neighbour_.size(); }
  // Thread t's spheres in pair loops and the FIRE passes: one range of every level (in level
  // order), each level cut into `threads` ranges of near-equal weight (its rows' pairs and one
  // per sphere). A level is in cell order along x first (spatial_order), so thread t's range of
  // every level covers about the same slab of the box, and a sphere's neighbours in the larger
  // levels are mostly its own thread's: their records and force lines stay in its core's cache
  // (a single cut of the whole order gave the larger spheres, at its end, to the last thread;
  // bench/README.md, session 30). thread_of()[i] is the thread of sphere i.
  const std::vector<IndexRange>& ranges(int t) const { return ranges_[static_cast<std::size_t>(t)]; }
  const std::uint16_t* thread_of() const { return thread_of_.data(); }
  int threads() const { return static_cast<int>(ranges_.size()); }
  const std::vector<std::size_t>& offsets() const { return offset_; }
  // Spheres per block of the force buffers' bookkeeping (ForceField): 16 KB of force records.
  // A buffer holds whole blocks, so a thread that reaches a few of another's spheres holds
  // their blocks: blocks of 4096 held 2–3× the spheres reached (bench/README.md, session 31).
  static constexpr std::size_t force_block = 512;
  std::size_t blocks() const { return (offset_.size() + force_block - 2) / force_block; }
  // touched(t)[b] != 0 when one of thread t's pairs reaches a sphere of block b that is
  // another thread's: the blocks of its force buffer it can write (its own spheres it writes
  // in the output).
  const std::uint8_t* touched(int t) const { return touched_.data() + static_cast<std::size_t>(t) * blocks(); }
  long builds() const { return builds_; }
  // Whether the last build found the pairs of levels p < q from level q's side.
  bool found_from_larger(std::size_t p, std::size_t q) const { return from_larger_[p * level_count_ + q] != 0; }
  double skin_factor() const { return kappa_; }

 private:
  // Skins of the level pairs for this build, from how far the last list's spheres moved.
  void adapt_skins(const std::vector<GridLevel>& levels, double scale);
  // How much of the gap of levels p ≤ q may be used up (the rebuild rule's left side):
  // moved[p] + moved[q] + max(S_p, S_q) + the references' error + the growth's sweep.
  static double gap_used(const std::vector<GridLevel>& levels, std::size_t p, std::size_t q, const std::vector<double>& moved,
                         const std::vector<double>& slack, double growth);
  // The skin of the pair of levels p and q in either order (skin_ holds p ≤ q).
  double pair_skin(std::size_t p, std::size_t q, std::size_t nl) const { return skin_[std::min(p, q) * nl + std::max(p, q)]; }
  // Every level binned at the current positions, cells sized for its widest skin.
  void bin_levels(const SphereState& s, std::vector<GridLevel>& levels, int threads) const;
  // level_of_ for the n spheres, and the reference positions at the build, on all threads.
  void mark_levels(const std::vector<GridLevel>& levels, std::size_t n, int threads);
  void keep_references(const SphereState& s, int threads);
  // ranges_ and thread_of_ from the rows' lengths (after a build or a splice).
  void assign_ranges(const std::vector<GridLevel>& levels, int threads);
  // touched_ from the ranges and the neighbours (after both are built).
  void mark_touched_blocks(int threads);
  // For each pair of levels p < q, whether its pairs are found from level q's spheres
  // searching level p's grid (1) or the other way round (0): the side with fewer expected
  // candidates and cell runs.
  void choose_search_sides(const std::vector<GridLevel>& levels, double scale);
  // The pairs of the level pairs searched from the larger side, as each smaller sphere's
  // partners (partner_start_, partner_); empty when every pair is searched from the smaller.
  void collect_partners(const SphereState& s, const std::vector<GridLevel>& levels, int threads);
  // Appends the neighbours j of sphere i (each pair once) within the cutoff; `candidates` is
  // the caller's scratch (kept from sphere to sphere, so that its room is reused).
  void find_pairs(const SphereState& s, const std::vector<GridLevel>& levels, std::size_t i,
                  std::vector<std::int32_t>& candidates, std::vector<std::int32_t>& out) const;
  // Appends the members j of one level within σ_ij + skin of sphere i (j > i if `same`): the
  // members of the cells within reach gathered into `candidates`, then tested in one loop.
  void search_level(const SphereState& s, const GridLevel& level, std::size_t i, bool same, double skin,
                    std::vector<std::int32_t>& candidates, std::vector<std::int32_t>& out) const;
  // Partial updates, each on all threads where it reads every sphere or row: the movers (flags
  // in mover_) and each level's largest displacement of the others; the movers' pairs (lower
  // index first) in the order found; the rows rewritten chunk by chunk, the movers' old pairs
  // taken out and these put in after each row's kept ones, and written back in place.
  std::vector<std::int32_t> select_movers(const SphereState& s, const std::vector<GridLevel>& levels,
                                          std::vector<double>& rest, int threads);
  std::vector<std::pair<std::int32_t, std::int32_t>> search_movers(const SphereState& s, std::vector<GridLevel>& levels,
                                                                   const std::vector<std::int32_t>& movers, int threads) const;
  void splice_rows(const std::vector<std::pair<std::int32_t, std::int32_t>>& added, int threads);

  double kappa_;
  std::vector<std::size_t> offset_;
  std::vector<std::int32_t> neighbour_;
  std::vector<std::vector<IndexRange>> ranges_;  // per thread, one range per level
  std::vector<std::uint16_t> thread_of_;          // the thread of each sphere
  std::vector<std::uint8_t> touched_;  // threads × blocks(), see touched()
  std::vector<float> x_ref_, y_ref_, z_ref_;
  double scale_ref_ = 0;
  std::vector<int> level_of_;                       // scratch of build()
  // The larger spheres' searches per chunk, freed once turned into partners. A build or a
  // splice writes its chunks into the list directly (ChunkAppender in the .cpp).
  std::vector<std::vector<std::int32_t>> found_;
  std::size_t expected_entries_ = 0;  // the last build's entries and a tenth: the next one's room
  std::vector<std::int32_t> partner_start_, partner_;     // larger partners of each sphere
  std::vector<double> skin_;            // skin of level pair (p, q), p ≤ q, caller's radius units
  std::vector<std::uint8_t> from_larger_;  // level pair (p, q), p < q: found from q's side
  std::size_t level_count_ = 0;
  long steps_ = 0;                      // steps since the last build
  std::vector<double> moved_;           // D_p + D_q + growth of each level pair at the last check
  bool tripped_ = false;                // the list ran out (as opposed to a forced build)
  long builds_ = 0;
  double mover_share_ = 0.0;
  std::vector<double> slack_;           // S_p of each level (rule above)
  std::vector<std::uint8_t> mover_;     // scratch of update_movers
  long updates_ = 0;
};

// Cell of coordinate u in [0, 1) on a grid of n cells per dimension.
inline int cell_of(double u, int n) {
  int c = static_cast<int>(u * n);
  return c < 0 ? 0 : (c >= n ? n - 1 : c);
}

// Minimum-image difference in the unit cube.
inline double min_image(double d) { return d - __builtin_nearbyint(d); }

// Squared displacement of sphere i since its reference position (single precision): the
// minimiser's move pass and the partial update's choice of movers.
inline double displacement2_sphere(std::size_t i, const double* px, const double* py, const double* pz, const float* xr,
                                   const float* yr, const float* zr) {
  const double dx = min_image(px[i] - xr[i]), dy = min_image(py[i] - yr[i]), dz = min_image(pz[i] - zr[i]);
  return dx * dx + dy * dy + dz * dz;
}

}  // namespace resos::kernels
