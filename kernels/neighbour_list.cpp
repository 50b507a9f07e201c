#include "kernels/neighbour_list.hpp"

#include <omp.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <numbers>
#include <numeric>
#include <stdexcept>
#include <thread>

#include "kernels/parallel.hpp"

namespace resos::kernels {

std::vector<GridLevel> make_levels(const std::vector<double>& sorted_radius) {
  // A level is a range of ascending radii: out of order, its r_min and r_max (hence its cells
  // and skins) would be wrong.
  if (!std::is_sorted(sorted_radius.begin(), sorted_radius.end()))
    throw std::invalid_argument("packing engine: the spheres' radii must be in ascending order");
  std::vector<GridLevel> levels;
  if (sorted_radius.empty()) return levels;
  const double r_top = sorted_radius.back();
  auto band = [&](double r) { return static_cast<int>(std::floor(std::log2(r_top / r))); };
  std::size_t i = 0;
  while (i < sorted_radius.size()) {
    const int b = band(sorted_radius[i]);
    std::size_t j = i;
    while (j < sorted_radius.size() && band(sorted_radius[j]) == b) ++j;
    GridLevel level;
    level.begin = i;
    level.end = j;
    level.r_min = sorted_radius[i];
    level.r_max = sorted_radius[j - 1];
    for (std::size_t k = i; k < j; ++k) level.radius_cubed += sorted_radius[k] * sorted_radius[k] * sorted_radius[k];
    levels.push_back(std::move(level));
    i = j;
  }
  return levels;
}

namespace {

// Extra list entries per sphere that a widened skin of a sparse level pair may add.
constexpr double kSparseEntries = 0.25;
// Partial updates: at most this share of the spheres may be movers, or the list is rebuilt.
constexpr double kMaxMovers = 0.01;
// Levels of at least this many spheres are binned on all threads.
constexpr std::size_t kParallelBin = 1 << 15;
// Spheres per chunk of the list build's dynamic schedule.
constexpr std::size_t kBuildChunk = 512;
// A chunk this far past the first one not yet written waits to start while that one is still
// being filled (its thread preempted): at most this many finished chunks wait in their buffers.
constexpr std::size_t kChunksAhead = 16;
// Cost of visiting one z-run of cells in a level search, in candidates tested: one state at
// size ratio 1000 built in the same 28 ms from either side, 2.2 M candidates and 0.75 M runs
// against 1.0 M and 0.91 M, gives about 26 ns per run against 3.8 ns per candidate.
constexpr double kRunCost = 7.0;

inline int wrap_any(int c, int n) {
  c %= n;
  return c < 0 ? c + n : c;
}

// Sphere i's test of one level's candidates: with j > i only in i's own level, and the skin
// of the pair of levels.
struct LevelSearch {
  const SphereState& s;
  std::size_t i;
  bool same;
  double skin;
};

// Sphere i's candidates of one level, the members of the cells within reach, are copied run
// by run into one array, then tested in one loop: a loop per run mispredicted its exit at
// every run (9 per sphere within a level of equal spheres). Runs are copied kCopy entries at a
// time, the overshoot overwritten by the next run, so a run of up to kCopy members is one
// predictable iteration.
constexpr std::int32_t kCopy = 8;

// Appends members [first, last) to cand at `at`, which has room for kCopy past them; returns
// the new end.
inline std::size_t copy_run(const std::vector<std::int32_t>& members, std::int32_t first, std::int32_t last,
                            std::int32_t* cand, std::size_t at) {
  const auto size = static_cast<std::int32_t>(members.size());
  const std::int32_t* from = members.data();
  for (std::int32_t k = first; k < last; k += kCopy) {
    std::int32_t* dst = cand + at + static_cast<std::size_t>(k - first);
    if (k + kCopy <= size) {
#pragma omp simd
      for (std::int32_t u = 0; u < kCopy; ++u) dst[u] = from[k + u];
    } else {
      for (std::int32_t u = 0; u < size - k; ++u) dst[u] = from[k + u];
    }
  }
  return at + static_cast<std::size_t>(last - first);
}

// Appends the candidates cand[0, count) within the cutoff σ_ij + skin of sphere i.
// Within its own level (j > i only) a quarter or more of the candidates j > i are pairs, and a
// branch per candidate mispredicts at most of them: there every candidate j > i is written at
// the end and the count moves on by one where it is a pair (the j ≤ i come first, in the
// runs of the cells before i's, and the branch on them is predicted). Across levels hits are
// rare, the branch is predicted, and writing every candidate would cost more (size ratio 1000:
// 21 → 29 ms a build).
void test_candidates(const LevelSearch& q, const std::int32_t* cand, std::size_t count, std::vector<std::int32_t>& out) {
  const SphereState& s = q.s;
  const double scale = s.scale;
  const std::size_t i = q.i;
  const double xi = s.x[i], yi = s.y[i], zi = s.z[i], ri = s.radius[i];
  const double *px = s.x.data(), *py = s.y.data(), *pz = s.z.data(), *rad = s.radius.data();
  const auto is_pair = [&](std::size_t j) {
    const double cut = scale * (ri + rad[j] + q.skin);
    const double dx = min_image(xi - px[j]), dy = min_image(yi - py[j]), dz = min_image(zi - pz[j]);
    return dx * dx + dy * dy + dz * dz < cut * cut;
  };
  if (!q.same) {
    for (std::size_t k = 0; k < count; ++k)
      if (is_pair(static_cast<std::size_t>(cand[k]))) out.push_back(cand[k]);
    return;
  }
  std::size_t found = out.size();
  out.resize(found + count);  // room for every candidate
  std::int32_t* dst = out.data();
  for (std::size_t k = 0; k < count; ++k) {
    const std::int32_t j = cand[k];
    const auto sj = static_cast<std::size_t>(j);
    if (sj <= i) continue;
    dst[found] = j;
    found += static_cast<std::size_t>(is_pair(sj));
  }
  out.resize(found);
}

// Runs fill(first, last, out) for every chunk [first, last) of kBuildChunk spheres (the last
// one shorter), handed out dynamically (small spheres search every larger level, large ones
// few: equal sphere counts per thread would leave one waiting), each chunk into its own list; a
// list that the caller joins in chunk order is the same whichever thread did which chunk.
// Returns the number of chunks.
template <class Fill>
std::size_t fill_chunks(std::size_t n, int threads, std::vector<std::vector<std::int32_t>>& lists, Fill fill) {
  const std::size_t chunks = (n + kBuildChunk - 1) / kBuildChunk;
  lists.resize(std::max(lists.size(), chunks));
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
  for (std::size_t chunk = 0; chunk < chunks; ++chunk) {
    // Filled on this thread's stack: the vectors of neighbouring chunks, which the other
    // threads fill, share cache lines with it (false sharing at each append).
    std::vector<std::int32_t> out = std::move(lists[chunk]);
    out.clear();
    fill(chunk * kBuildChunk, std::min(n, (chunk + 1) * kBuildChunk), out);
    lists[chunk] = std::move(out);
  }
  return chunks;
}

// Each vector swapped with an empty one: clear() would keep its memory.
template <class... V>
void free_storage(V&... v) {
  ((V().swap(v)), ...);
}

// The chunks of rows written into the list in chunk order as they finish (the rows' counts in
// offset[i + 1] turned into offsets on the way): a chunk finished before an earlier one waits
// in its buffer, the others go straight in, so the pairs are held about once. Joining every
// chunk's list at the end held them twice: at 10^6 spheres in an overlapping quench, 43 MB of
// chunks beside a 61 MB list (bench/README.md, "One list at a build"). Every call holds one
// lock (fill_in_order's critical section).
class ChunkAppender {
 public:
  // A build: the list is written afresh (nothing reads its old entries), with room for the
  // expected entries (the last build's and a tenth).
  ChunkAppender(std::vector<std::size_t>& offset, std::vector<std::int32_t>& list, std::size_t expected)
      : offset_(offset), list_(list), expected_(expected) {
    start(0);
  }
  // A splice: the list is rewritten in place while the fills read its old rows, so a chunk is
  // written only once every chunk whose old entries it would cover has been read (old_start[c]:
  // chunk c's first old entry). `room` bounds the new length.
  ChunkAppender(std::vector<std::size_t>& offset, std::vector<std::int32_t>& list, const std::vector<std::size_t>& old_start,
                std::size_t room)
      : offset_(offset), list_(list), old_start_(&old_start) {
    start(room);
  }
  std::size_t chunks() const { return waiting_.size(); }
  std::size_t rows() const { return offset_.size() - 1; }
  std::size_t written() const { return cursor_; }
  // A buffer for chunk c into `out` (a spare one of a written chunk, or a new one) and true;
  // false while c must wait (kChunksAhead past the first chunk not written, still being filled).
  bool take(std::size_t c, std::vector<std::int32_t>& out) {
    if (c > next_ + kChunksAhead && !done_[next_]) return false;
    if (!spare_.empty()) {
      out = std::move(spare_.back());
      spare_.pop_back();
    }
    return true;
  }
  // Chunk c's pairs are in `pairs` and its rows' counts in offset: written with every finished
  // chunk after it that may now follow on.
  void finish(std::size_t c, std::vector<std::int32_t>&& pairs) {
    waiting_[c] = std::move(pairs);
    done_[c] = 1;
    for (; next_ < chunks() && done_[next_] && old_entries_read(next_); ++next_) write(next_);
  }

 private:
  void start(std::size_t room) {
    waiting_.resize((rows() + kBuildChunk - 1) / kBuildChunk);
    done_.assign(waiting_.size(), 0);
    offset_[0] = 0;
    if (old_start_ == nullptr) {
      list_.clear();  // its capacity is kept: lists change little between builds
      return;
    }
    // A splice's list that outgrows its capacity takes a tenth to spare for the next splices.
    if (room > list_.capacity()) list_.reserve(room + room / 10);
    list_.resize(room);
  }
  // In place: the old entries that chunk c's rows would cover are all read.
  bool old_entries_read(std::size_t c) const {
    if (old_start_ == nullptr) return true;
    const std::size_t end = cursor_ + waiting_[c].size();
    for (std::size_t m = c + 1; m < chunks() && (*old_start_)[m] < end; ++m)
      if (!done_[m]) return false;
    return true;
  }
  void write(std::size_t c) {
    const std::size_t first = c * kBuildChunk, last = std::min(rows(), first + kBuildChunk);
    for (std::size_t i = first; i < last; ++i) offset_[i + 1] += offset_[i];
    std::vector<std::int32_t>& b = waiting_[c];
    if (old_start_ == nullptr) {
      make_room(cursor_ + b.size(), last);
      list_.insert(list_.end(), b.begin(), b.end());
    } else {
      std::copy(b.begin(), b.end(), list_.begin() + static_cast<std::ptrdiff_t>(cursor_));
    }
    cursor_ += b.size();
    b.clear();
    spare_.push_back(std::move(b));
  }
  // A build short of room: the expected length, else this build's so far scaled to all rows
  // with a quarter to spare (reserved pages never written cost no memory).
  void make_room(std::size_t need, std::size_t rows_done) {
    if (need <= list_.capacity()) return;
    const double scaled = 1.25 * static_cast<double>(need) * static_cast<double>(rows()) / static_cast<double>(rows_done);
    list_.reserve(std::max({need, expected_ > list_.capacity() ? expected_ : 0, static_cast<std::size_t>(scaled)}));
  }

  std::vector<std::size_t>& offset_;
  std::vector<std::int32_t>& list_;
  std::size_t expected_ = 0;
  const std::vector<std::size_t>* old_start_ = nullptr;  // a splice's old chunk starts; null for a build
  std::vector<std::vector<std::int32_t>> waiting_, spare_;
  std::vector<char> done_;
  std::size_t next_ = 0, cursor_ = 0;
};

// Runs fill(first, last, out) for every chunk of kBuildChunk spheres on a dynamic schedule
// (as fill_chunks does), each chunk written into the list in order as it finishes. A thread
// kChunksAhead past a chunk still being filled yields until it is in.
template <class Fill>
void fill_in_order(int threads, ChunkAppender& appender, Fill fill) {
  const std::size_t chunks = appender.chunks(), n = appender.rows();
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
  for (std::size_t chunk = 0; chunk < chunks; ++chunk) {
    std::vector<std::int32_t> out;
    bool taken = false;
    while (!taken) {
#pragma omp critical(resos_list_append)
      taken = appender.take(chunk, out);
      if (!taken) std::this_thread::yield();
    }
    fill(chunk * kBuildChunk, std::min(n, (chunk + 1) * kBuildChunk), out);
#pragma omp critical(resos_list_append)
    appender.finish(chunk, std::move(out));
  }
}

}  // namespace

void bin_level(const SphereState& s, GridLevel& level, double scale, double max_skin, int threads) {
  const std::size_t count = level.end - level.begin;
  // Cell edge ≥ the largest cutoff of a pair with a sphere of this level: 2·R_max + skin.
  const double cutoff = scale * (2.0 * level.r_max + max_skin);
  int n = std::max(1, static_cast<int>(std::floor(1.0 / cutoff)));
  // Sparse levels get no more cells than ~4 per sphere: coarser cells only add candidates.
  const double cap = std::cbrt(4.0 * static_cast<double>(count) + 27.0);
  n = std::min(n, std::max(1, static_cast<int>(cap)));
  level.cells = n;
  const std::size_t ncell = static_cast<std::size_t>(n) * n * n;
  level.cell_start.resize(ncell + 1);
  level.members.resize(count);
  // Counting sort by cell, the members of a cell ascending. Dense levels (no more cells than
  // spheres) on all threads: each counts its static range's spheres per cell and writes them
  // after the lower ranges' ones in each cell, which is one thread's order.
  // The cell is computed twice (count, then place): cheaper in memory than keeping it.
  const int parts = threads > 1 && ncell <= count && count >= kParallelBin ? threads : 1;
  // Per range of spheres, per cell: its count, then its next slot. Zeroed by the range's thread
  // (a vector would zero it on one thread: 6 MB for 10^6 equal spheres, at every binning).
  const std::unique_ptr<std::int32_t[]> slot(new std::int32_t[static_cast<std::size_t>(parts) * ncell]);
  std::vector<std::int32_t> cell_total(static_cast<std::size_t>(parts), 0);     // per range of cells: its members
  const auto cell = [&](std::size_t i) {
    return static_cast<std::size_t>((cell_of(s.x[i], n) * n + cell_of(s.y[i], n)) * n + cell_of(s.z[i], n));
  };
#pragma omp parallel num_threads(parts)
  {
    const int t = omp_get_thread_num();
    const IndexRange r = static_range(count, t, parts);
    std::int32_t* mine = slot.get() + static_cast<std::size_t>(t) * ncell;
    std::fill(mine, mine + ncell, 0);
    for (std::size_t k = r.begin; k < r.end; ++k) ++mine[cell(level.begin + k)];
    // The cells' offsets, a scan on all threads: each sums its static range of cells, then
    // writes their offsets from the sum of the lower ranges' totals (integers: any order).
    const IndexRange cells = static_range(ncell, t, parts);
    std::int32_t total = 0;
#pragma omp barrier
    for (std::size_t c = cells.begin; c < cells.end; ++c)
      for (std::size_t u = 0; u < static_cast<std::size_t>(parts); ++u) total += slot[u * ncell + c];
    cell_total[static_cast<std::size_t>(t)] = total;
#pragma omp barrier
    std::int32_t at = 0;
    for (int u = 0; u < t; ++u) at += cell_total[static_cast<std::size_t>(u)];
    for (std::size_t c = cells.begin; c < cells.end; ++c) {
      level.cell_start[c] = at;
      for (std::size_t u = 0; u < static_cast<std::size_t>(parts); ++u) {
        const std::int32_t in_range = slot[u * ncell + c];
        slot[u * ncell + c] = at;
        at += in_range;
      }
    }
    if (t == parts - 1) level.cell_start[ncell] = at;
#pragma omp barrier
    for (std::size_t k = r.begin; k < r.end; ++k) {
      const std::size_t i = level.begin + k;
      level.members[static_cast<std::size_t>(mine[cell(i)]++)] = static_cast<std::int32_t>(i);
    }
  }
}

void spatial_order(SphereState& s, const std::vector<GridLevel>& levels, double scale, double kappa) {
  const std::size_t n = s.size();
  std::vector<std::uint64_t> key(n);
  for (std::size_t q = 0; q < levels.size(); ++q) {
    const double cutoff = 2.0 * scale * levels[q].r_max * (1.0 + kappa);
    const int m = std::max(1, std::min(1024, static_cast<int>(std::floor(1.0 / cutoff))));
    for (std::size_t i = levels[q].begin; i < levels[q].end; ++i) {
      const std::uint64_t c = (static_cast<std::uint64_t>(cell_of(s.x[i], m)) * m + cell_of(s.y[i], m)) * m + cell_of(s.z[i], m);
      key[i] = (static_cast<std::uint64_t>(q) << 40) | c;
    }
  }
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  // Keys are made unique by the index: the order is deterministic whatever the sort's schedule.
  tbb::parallel_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return key[a] < key[b] || (key[a] == key[b] && a < b); });
  auto permute = [&](auto& v) {
    auto copy = v;
    for (std::size_t k = 0; k < n; ++k) v[k] = copy[order[k]];
  };
  permute(s.x); permute(s.y); permute(s.z);
  permute(s.vx); permute(s.vy); permute(s.vz);
  permute(s.radius); permute(s.id);
}


void NeighbourList::invalidate() {
  free_storage(offset_, neighbour_, ranges_, thread_of_, touched_, x_ref_, y_ref_, z_ref_, level_of_, found_, partner_start_, partner_,
               mover_);
}

void NeighbourList::build(const SphereState& s, std::vector<GridLevel>& levels, int threads) {
  const std::size_t n = s.size();
  const std::size_t nl = levels.size();
  adapt_skins(levels, s.scale);
  bin_levels(s, levels, threads);
  choose_search_sides(levels, s.scale);
  mark_levels(levels, n, threads);
  collect_partners(s, levels, threads);
  // Counts go straight into offset_[i + 1] (every row's), summed to offsets below (no scratch array).
  offset_.resize(n + 1);
  ChunkAppender appender(offset_, neighbour_, expected_entries_);
  fill_in_order(threads, appender, [&](std::size_t first, std::size_t last, std::vector<std::int32_t>& out) {
    std::vector<std::int32_t> candidates;
    for (std::size_t i = first; i < last; ++i) {
      const std::size_t before = out.size();
      find_pairs(s, levels, i, candidates, out);
      offset_[i + 1] = out.size() - before;
    }
  });
  expected_entries_ = neighbour_.size() + neighbour_.size() / 10;
  assign_ranges(levels, threads);
  mark_touched_blocks(threads);

  keep_references(s, threads);
  scale_ref_ = s.scale;
  slack_.assign(nl, 0.0);
  ++builds_;
}

void NeighbourList::mark_levels(const std::vector<GridLevel>& levels, std::size_t n, int threads) {
  level_of_.resize(n);
#pragma omp parallel num_threads(threads)
  {
    const IndexRange r = static_range(n, omp_get_thread_num(), threads);
    for (std::size_t q = 0; q < levels.size(); ++q) {
      const std::size_t b = std::max(r.begin, levels[q].begin), e = std::min(r.end, levels[q].end);
      for (std::size_t i = b; i < e; ++i) level_of_[i] = static_cast<int>(q);
    }
  }
}

void NeighbourList::keep_references(const SphereState& s, int threads) {
  const std::size_t n = s.size();
  x_ref_.resize(n);
  y_ref_.resize(n);
  z_ref_.resize(n);
#pragma omp parallel for schedule(static) num_threads(threads)
  for (std::size_t i = 0; i < n; ++i) {
    x_ref_[i] = static_cast<float>(s.x[i]);
    y_ref_[i] = static_cast<float>(s.y[i]);
    z_ref_[i] = static_cast<float>(s.z[i]);
  }
}

bool NeighbourList::update_movers(const SphereState& s, std::vector<GridLevel>& levels, int threads) {
  const std::size_t n = s.size(), nl = levels.size();
  // Only at a scale at least the build's: a pair looked at now then keeps a gap of at least
  // scale_b·skin, and the rule's growth term, counted from the build, covers any later growth.
  if (mover_share_ <= 0.0 || slack_.size() != nl || s.scale < scale_ref_) return false;
  std::vector<double> rest(nl, 0.0);
  const std::vector<std::int32_t> movers = select_movers(s, levels, rest, threads);
  if (static_cast<double>(movers.size()) > kMaxMovers * static_cast<double>(n)) return false;
  // With the movers reset, the others' d_i + d_j + S must leave a fifth of every skin.
  std::vector<double> slack(nl);
  for (std::size_t p = 0; p < nl; ++p) slack[p] = std::max(slack_[p], rest[p]);
  const double growth = std::max(0.0, s.scale - scale_ref_);
  for (std::size_t p = 0; p < nl; ++p)
    for (std::size_t q = p; q < nl; ++q)
      if (gap_used(levels, p, q, rest, slack, growth) >= 0.8 * scale_ref_ * skin_[p * nl + q]) return false;
  splice_rows(search_movers(s, levels, movers, threads), threads);
  for (const std::int32_t m : movers) {
    const auto i = static_cast<std::size_t>(m);
    x_ref_[i] = static_cast<float>(s.x[i]);
    y_ref_[i] = static_cast<float>(s.y[i]);
    z_ref_[i] = static_cast<float>(s.z[i]);
  }
  slack_ = std::move(slack);
  assign_ranges(levels, threads);
  mark_touched_blocks(threads);
  ++updates_;
  return true;
}

std::vector<std::int32_t> NeighbourList::select_movers(const SphereState& s, const std::vector<GridLevel>& levels,
                                                       std::vector<double>& rest, int threads) {
  const std::size_t n = s.size(), nl = levels.size();
  // A level's allowance: the smallest skin of its pairs of levels, in unit-box lengths.
  std::vector<double> allowance(nl, 0.0);
  for (std::size_t p = 0; p < nl; ++p) {
    double smallest = pair_skin(p, p, nl);
    for (std::size_t q = 0; q < nl; ++q) smallest = std::min(smallest, pair_skin(p, q, nl));
    allowance[p] = mover_share_ * scale_ref_ * smallest;
  }
  mover_.resize(n);
  // Each thread its static range: its movers ascending (joined in thread order), and its
  // levels' largest displacement of the others, kept apart from the other threads' (shared
  // slots would share a cache line).
  std::vector<double> rest_of(static_cast<std::size_t>(threads) * nl, 0.0);
  const double *px = s.x.data(), *py = s.y.data(), *pz = s.z.data();
  const float *xr = x_ref_.data(), *yr = y_ref_.data(), *zr = z_ref_.data();
  std::vector<std::int32_t> movers = joined_by_range<std::int32_t>(n, threads, [&](int t, IndexRange r, std::vector<std::int32_t>& mine) {
    std::vector<double> mine_rest(nl, 0.0);
    for (std::size_t i = r.begin; i < r.end; ++i) {
      const auto p = static_cast<std::size_t>(level_of_[i]);
      const double d = std::sqrt(displacement2_sphere(i, px, py, pz, xr, yr, zr)) + ref_error;
      mover_[i] = d > allowance[p];
      if (mover_[i]) {
        mine.push_back(static_cast<std::int32_t>(i));
      } else {
        mine_rest[p] = std::max(mine_rest[p], d);
      }
    }
    std::copy(mine_rest.begin(), mine_rest.end(), rest_of.begin() + static_cast<std::ptrdiff_t>(static_cast<std::size_t>(t) * nl));
  });
  for (int t = 0; t < threads; ++t)
    for (std::size_t p = 0; p < nl; ++p) rest[p] = std::max(rest[p], rest_of[static_cast<std::size_t>(t) * nl + p]);
  return movers;
}

std::vector<std::pair<std::int32_t, std::int32_t>> NeighbourList::search_movers(const SphereState& s, std::vector<GridLevel>& levels,
                                                                                const std::vector<std::int32_t>& movers, int threads) const {
  const std::size_t nl = levels.size();
  bin_levels(s, levels, threads);
  // Each thread searches a static range of the movers; joined in thread order, the pairs are
  // one thread's, in the order found.
  using Pair = std::pair<std::int32_t, std::int32_t>;
  std::vector<Pair> added = joined_by_range<Pair>(movers.size(), threads, [&](int, IndexRange r, std::vector<Pair>& mine) {
    std::vector<std::int32_t> found, candidates;
    for (std::size_t k = r.begin; k < r.end; ++k) {
      const std::int32_t m = movers[k];
      const auto i = static_cast<std::size_t>(m);
      const auto p = static_cast<std::size_t>(level_of_[i]);
      found.clear();
      for (std::size_t q = 0; q < nl; ++q) search_level(s, levels[q], i, false, pair_skin(p, q, nl), candidates, found);
      // Every pair once: a pair of two movers is the smaller one's to add.
      for (const std::int32_t j : found)
        if (j != m && !(mover_[static_cast<std::size_t>(j)] && j < m)) mine.emplace_back(std::min(m, j), std::max(m, j));
    }
  });
  std::stable_sort(added.begin(), added.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  return added;
}

void NeighbourList::splice_rows(const std::vector<std::pair<std::int32_t, std::int32_t>>& added, int threads) {
  const std::size_t n = offset_.size() - 1;
  // Each chunk of rows rewritten into a buffer, then written back into the list in place, in
  // chunk order (ChunkAppender): a row keeps its pairs without a mover, then takes its added
  // pairs (ascending by row, in the order found). A chunk reads and rewrites only its own
  // offsets offset_[first + 1 .. last]; its first row's old start is read before any is written.
  std::vector<std::size_t> chunk_start((n + kBuildChunk - 1) / kBuildChunk);
  for (std::size_t c = 0; c < chunk_start.size(); ++c) chunk_start[c] = offset_[c * kBuildChunk];
  // The new rows hold at most the old pairs and the added ones.
  ChunkAppender appender(offset_, neighbour_, chunk_start, offset_[n] + added.size());
  const std::int32_t* nb = neighbour_.data();  // read by the fills, written behind them
  const auto fill = [&](std::size_t first, std::size_t last, std::vector<std::int32_t>& out) {
    const auto row_of = [](const auto& pair, std::int32_t row) { return pair.first < row; };
    auto a = std::lower_bound(added.begin(), added.end(), static_cast<std::int32_t>(first), row_of);
    const auto a_end = std::lower_bound(a, added.end(), static_cast<std::int32_t>(last), row_of);
    std::size_t row_begin = chunk_start[first / kBuildChunk];
    // Room for the chunk's old pairs and its new ones (sized exactly, not doubled); every old
    // pair is written and the count moves on where it holds no mover (no branch to mispredict).
    out.resize(offset_[last] - row_begin + static_cast<std::size_t>(a_end - a));
    std::int32_t* dst = out.data();
    std::size_t w = 0;
    for (std::size_t r = first; r < last; ++r) {
      const std::size_t row_end = offset_[r + 1], before = w;
      if (!mover_[r])
        for (std::size_t k = row_begin; k < row_end; ++k) {
          dst[w] = nb[k];
          w += !mover_[static_cast<std::size_t>(nb[k])];
        }
      for (; a != a_end && static_cast<std::size_t>(a->first) == r; ++a) dst[w++] = a->second;
      offset_[r + 1] = w - before;
      row_begin = row_end;
    }
    out.resize(w);
  };
  fill_in_order(threads, appender, fill);
  neighbour_.resize(appender.written());
}

void NeighbourList::bin_levels(const SphereState& s, std::vector<GridLevel>& levels, int threads) const {
  const std::size_t nl = levels.size();
  for (std::size_t q = 0; q < nl; ++q) {
    double widest = 0.0;
    for (std::size_t p = 0; p <= q; ++p) widest = std::max(widest, skin_[p * nl + q]);
    bin_level(s, levels[q], s.scale, widest, threads);
  }
}

void NeighbourList::assign_ranges(const std::vector<GridLevel>& levels, int threads) {
  // A sphere's thread takes two bytes (2 MB at 10^6 spheres): up to 65 536 threads, as --threads.
  if (threads < 1 || threads > 65536) throw std::invalid_argument("packing engine: threads must be in [1, 65536]");
  const auto T = static_cast<std::size_t>(threads);
  ranges_.assign(T, {});
  thread_of_.resize(offset_.size() - 1);
  // Weight before sphere i: offset_[i] + i (its rows' pairs and one per sphere), increasing.
  const auto weight = [&](std::size_t i) { return static_cast<double>(offset_[i] + i); };
  for (const GridLevel& level : levels) {
    const double w0 = weight(level.begin), total = weight(level.end) - w0;
    std::size_t cut = level.begin;
    for (std::size_t t = 0; t < T; ++t) {
      const double goal = w0 + total * static_cast<double>(t + 1) / static_cast<double>(T);
      std::size_t next = level.end;
      if (t + 1 < T) {  // the first sphere at or past the goal (weight increases)
        std::size_t lo = cut, hi = level.end;
        while (lo < hi) {
          const std::size_t mid = lo + (hi - lo) / 2;
          if (weight(mid) < goal) lo = mid + 1;
          else hi = mid;
        }
        next = lo;
      }
      ranges_[t].push_back({cut, next});
      std::fill(thread_of_.begin() + static_cast<std::ptrdiff_t>(cut), thread_of_.begin() + static_cast<std::ptrdiff_t>(next),
                static_cast<std::uint16_t>(t));
      cut = next;
    }
  }
}

void NeighbourList::mark_touched_blocks(int threads) {
  const std::size_t nb = blocks();
  touched_.assign(static_cast<std::size_t>(threads) * nb, 0);
#pragma omp parallel for schedule(static) num_threads(threads)
  for (int t = 0; t < threads; ++t) {
    std::uint8_t* mark = touched_.data() + static_cast<std::size_t>(t) * nb;
    for (const IndexRange& r : ranges_[static_cast<std::size_t>(t)])
      for (std::size_t k = offset_[r.begin]; k < offset_[r.end]; ++k) {
        const auto j = static_cast<std::size_t>(neighbour_[k]);
        if (thread_of_[j] != t) mark[j / force_block] = 1;
      }
  }
}

void NeighbourList::adapt_skins(const std::vector<GridLevel>& levels, double scale) {
  const std::size_t nl = levels.size();
  if (skin_.size() != nl * nl) {
    // Skin of pair (p, q), p ≤ q: 2κ·r_min,p to start with (caller's radius units).
    skin_.assign(nl * nl, 0.0);
    for (std::size_t p = 0; p < nl; ++p)
      for (std::size_t q = p; q < nl; ++q) skin_[p * nl + q] = 2.0 * kappa_ * levels[p].r_min;
    moved_.assign(nl * nl, 0.0);
    steps_ = 0;
    tripped_ = false;
  }
  // When the list lasted fewer than 8 steps, every pair of levels that used at least half its
  // skin widens to what 8 steps at the speed just seen need, at least doubling, up to a cap set
  // by what the wider skin costs in list length. Calm again, skins shrink back.
  if (tripped_ && steps_ < 8) {
    for (std::size_t p = 0; p < nl; ++p) {
      // Dense levels (a jammed network: the skin's cost grows with its cube) may double their
      // skin once; sparse levels of rattlers, whose lists stay short, up to eight times.
      const double level_volume = 4.0 / 3.0 * std::numbers::pi * scale * scale * scale * levels[p].radius_cubed;  // in the unit box
      const double same_cap = (level_volume > 0.05 ? 4.0 : 16.0) * kappa_ * levels[p].r_min;
      for (std::size_t q = p; q < nl; ++q) {
        double& skin = skin_[p * nl + q];
        const double used = moved_[p * nl + q];
        if (used < 0.5 * skin) continue;
        // Sparse level q: a skin s adds n_q·4π/3·((a + s)³ − a³) entries per sphere of level p,
        // a = R_max,p + R_max,q; at most kSparseEntries of them.
        const double a = scale * (levels[p].r_max + levels[q].r_max);
        const double n_q = static_cast<double>(levels[q].end - levels[q].begin);
        const double sparse_cap = (std::cbrt(a * a * a + kSparseEntries * 3.0 / (4.0 * std::numbers::pi * n_q)) - a) / scale;
        const double cap = std::max({2.0 * kappa_ * levels[q].r_min, same_cap, sparse_cap});
        const double wanted = std::max(2.0 * skin, used * 8.0 / static_cast<double>(std::max<long>(steps_, 1)));
        skin = std::max(skin, std::min(wanted, cap));
      }
    }
  } else if (steps_ >= 64) {
    for (std::size_t p = 0; p < nl; ++p)
      for (std::size_t q = p; q < nl; ++q)
        skin_[p * nl + q] = std::max(2.0 * kappa_ * levels[p].r_min, 0.7 * skin_[p * nl + q]);
  }
  steps_ = 0;
  tripped_ = false;
}

void NeighbourList::choose_search_sides(const std::vector<GridLevel>& levels, double scale) {
  // Expected work of one sphere's search of level L: v² z-runs and v³·n_L/m_L³ candidates, with
  // v = min(m_L, b·m_L + 1) the cells per dimension an interval of b = 2·reach overlaps.
  // A z-run costs about kRunCost candidates (the cell_start loads and the call).
  const std::size_t nl = levels.size();
  const auto search_cost = [&](const GridLevel& level, double box) {
    const double m = level.cells;
    const double v = std::min(m, box * m + 1.0);
    const double count = static_cast<double>(level.end - level.begin);
    return kRunCost * v * v + v * v * v * count / (m * m * m);
  };
  level_count_ = nl;
  from_larger_.assign(nl * nl, 0);
  for (std::size_t p = 0; p < nl; ++p)
    for (std::size_t q = p + 1; q < nl; ++q) {
      const double box = 2.0 * scale * (levels[p].r_max + levels[q].r_max + skin_[p * nl + q]);
      const double n_p = static_cast<double>(levels[p].end - levels[p].begin);
      const double n_q = static_cast<double>(levels[q].end - levels[q].begin);
      from_larger_[p * nl + q] = n_q * search_cost(levels[p], box) < n_p * search_cost(levels[q], box);
    }
}

void NeighbourList::search_level(const SphereState& s, const GridLevel& level, std::size_t i, bool same,
                                 double skin, std::vector<std::int32_t>& candidates, std::vector<std::int32_t>& out) const {
  const int m = level.cells;
  // Cells within reach of i: R_i + R_max of the level + the skin of the pair of levels.
  const double reach = s.scale * (s.radius[i] + level.r_max + skin);
  int lo[3], span[3];
  const double u[3] = {s.x[i], s.y[i], s.z[i]};
  for (int a = 0; a < 3; ++a) {
    lo[a] = static_cast<int>(std::floor((u[a] - reach) * m));
    const int hi = static_cast<int>(std::floor((u[a] + reach) * m));
    span[a] = std::min(hi - lo[a] + 1, m);
  }
  const auto next = [m](int c) { return c + 1 == m ? 0 : c + 1; };
  const int b0 = wrap_any(lo[1], m), c0 = wrap_any(lo[2], m);
  // Along z a row's cells are consecutive in the cell order, so their members are one run of
  // `members` (two where the row wraps), copied whole rather than cell by cell, in the same order.
  const int z_first = std::min(span[2], m - c0);
  const std::int32_t* start = level.cell_start.data();
  std::size_t count = 0;  // candidates[0, count): the runs' members so far
  const auto add_run = [&](std::int32_t first, std::int32_t last) {
    if (count + static_cast<std::size_t>(last - first) + kCopy > candidates.size())
      candidates.resize(2 * (count + static_cast<std::size_t>(last - first) + kCopy));
    count = copy_run(level.members, first, last, candidates.data(), count);
  };
  for (int a = 0, ca = wrap_any(lo[0], m); a < span[0]; ++a, ca = next(ca))
    for (int b = 0, cb = b0; b < span[1]; ++b, cb = next(cb)) {
      const int row = (ca * m + cb) * m;
      add_run(start[row + c0], start[row + c0 + z_first]);
      if (z_first < span[2]) add_run(start[row], start[row + span[2] - z_first]);
    }
  test_candidates(LevelSearch{s, i, same, skin}, candidates.data(), count, out);
}

void NeighbourList::collect_partners(const SphereState& s, const std::vector<GridLevel>& levels, int threads) {
  // The larger spheres' searches, each sphere i written as the marker −(i + 1) followed by the
  // smaller neighbours it found; then turned around into each smaller sphere's partners, in
  // ascending index (the order of the markers), so that every pair stays in the smaller
  // sphere's row and the force kernel's memory order is the same whichever side searched.
  const std::size_t n = s.size(), nl = levels.size();
  partner_start_.clear();
  partner_.clear();
  std::vector<char> searches(nl, 0);  // level q searches some smaller level
  for (std::size_t p = 0; p < nl; ++p)
    for (std::size_t q = p + 1; q < nl; ++q) searches[q] = searches[q] || from_larger_[p * nl + q];
  if (std::find(searches.begin(), searches.end(), 1) == searches.end()) return;
  const std::size_t chunks = fill_chunks(n, threads, found_, [&](std::size_t first, std::size_t last, std::vector<std::int32_t>& out) {
    std::vector<std::int32_t> candidates;
    for (std::size_t i = first; i < last; ++i) {
      const std::size_t q = static_cast<std::size_t>(level_of_[i]);
      if (!searches[q]) continue;
      out.push_back(-static_cast<std::int32_t>(i) - 1);
      for (std::size_t p = 0; p < q; ++p)
        if (from_larger_[p * nl + q]) search_level(s, levels[p], i, false, skin_[p * nl + q], candidates, out);
    }
  });
  // Counting sort by the smaller sphere: partner_start_[j] ends as the first of j's partners.
  partner_start_.assign(n + 1, 0);
  for (std::size_t c = 0; c < chunks; ++c)
    for (const std::int32_t j : found_[c])
      if (j >= 0) ++partner_start_[static_cast<std::size_t>(j) + 1];
  for (std::size_t j = 0; j < n; ++j) partner_start_[j + 1] += partner_start_[j];
  partner_.resize(static_cast<std::size_t>(partner_start_[n]));
  std::int32_t owner = 0;
  for (std::size_t c = 0; c < chunks; ++c)
    for (const std::int32_t j : found_[c]) {
      if (j < 0) owner = -j - 1;
      else partner_[static_cast<std::size_t>(partner_start_[static_cast<std::size_t>(j)]++)] = owner;
    }
  for (std::size_t j = n; j > 0; --j) partner_start_[j] = partner_start_[j - 1];  // back to starts
  partner_start_[0] = 0;
  free_storage(found_);  // its memory serves the list's chunks next
}

void NeighbourList::find_pairs(const SphereState& s, const std::vector<GridLevel>& levels, std::size_t i,
                               std::vector<std::int32_t>& candidates, std::vector<std::int32_t>& out) const {
  // Sphere i of level p searches its own level (j > i) and each larger level q whose pairs
  // with p are found from the smaller side; for the others it takes the partners the spheres
  // of q found (ascending, so level by level). Every pair once, in the smaller sphere's row.
  const std::size_t nl = levels.size();
  const std::size_t p = static_cast<std::size_t>(level_of_[i]);
  const std::int32_t* partner = partner_.data();
  const std::int32_t* partner_end = partner;
  if (!partner_start_.empty()) {
    partner += partner_start_[i];
    partner_end = partner_.data() + partner_start_[i + 1];
  }
  for (std::size_t q = p; q < nl; ++q) {
    if (q > p && from_larger_[p * nl + q]) {
      const auto last = static_cast<std::int32_t>(levels[q].end);
      while (partner < partner_end && *partner < last) out.push_back(*partner++);
      continue;
    }
    search_level(s, levels[q], i, q == p, skin_[p * nl + q], candidates, out);
  }
}

double NeighbourList::gap_used(const std::vector<GridLevel>& levels, std::size_t p, std::size_t q, const std::vector<double>& moved,
                               const std::vector<double>& slack, double growth) {
  const double sweep = growth * (levels[p].r_max + levels[q].r_max);
  return moved[p] + moved[q] + std::max(slack[p], slack[q]) + 2.0 * ref_error + sweep;
}

bool NeighbourList::needs_rebuild(const std::vector<double>& displacement, double scale,
                                  const std::vector<GridLevel>& levels) {
  ++steps_;
  const double growth = std::max(0.0, scale - scale_ref_);
  const std::size_t nl = levels.size();
  // D_p + D_q + Δscale·(r_max,p + r_max,q) of every pair; kept for the next build's skins.
  bool trip = false;
  for (std::size_t p = 0; p < nl; ++p)
    for (std::size_t q = p; q < nl; ++q) {
      const double sweep = growth * (levels[p].r_max + levels[q].r_max);
      moved_[p * nl + q] = (displacement[p] + displacement[q] + sweep) / scale_ref_;
      trip = trip || gap_used(levels, p, q, displacement, slack_, growth) >= scale_ref_ * skin_[p * nl + q];
    }
  if (!trip) return false;
  tripped_ = true;
  return true;
}

}  // namespace resos::kernels
