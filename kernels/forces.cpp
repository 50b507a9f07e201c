#include "kernels/forces.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <ctime>

#include "kernels/contact_compaction.hpp"
#include "kernels/parallel.hpp"

namespace resos::kernels {

namespace {

// CPU time of the calling thread: phases timed by it do not count the time it was preempted.
double thread_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// One block of the half list's pairs in flight: each pair's owner i with its centre and radius
// (copied along the row, so that the pair law loads only the neighbours j by index), and the force on
// the owner and the contact stiffness of each pair, from the law (phase 1) to the scatter (phase 2).
struct PairBlock {
  static constexpr std::size_t size = 512;
  // Rows are written this many entries at a time: a row of up to 8 pairs (equal spheres have
  // 5.3 on average) is one 64-byte store per array of doubles (measured in bench/README.md).
  static constexpr std::size_t pad = 8;
  alignas(64) std::int32_t owner[size + pad];
  alignas(64) double ox[size + pad], oy[size + pad], oz[size + pad], orad[size + pad];
  alignas(64) double px[size], py[size], pz[size], pk[size];
  alignas(64) std::uint32_t contact[size];  // the pairs in contact (k with pk[k] > 0), in order
  std::size_t first = 0;  // the block's first pair in the list
  std::size_t m = 0;      // pairs in the block
};

// The owners of pairs [b.first, b.first + b.m), from `owner` (the row the block starts in) on,
// and their centres and radii. Each row is written `pad` entries at a time from its first pair
// in the block, the overshoot overwritten by the rows after it: one branch per row, which is
// predictable, instead of one per pair, which mispredicts at every row's end (rows of 0–10
// pairs). Returns the last owner whose row starts before the block's end: the next block's first row.
std::size_t fill_owners(PairBlock& b, std::size_t owner, const std::size_t* offset, const SphereState& s) {
  const std::size_t end = b.first + b.m;
  std::size_t o = owner;
  for (; offset[o] < end; ++o) {
    const std::size_t row_begin = std::max(offset[o], b.first) - b.first;
    const std::size_t row_end = std::min(offset[o + 1], end) - b.first;
    const auto io = static_cast<std::int32_t>(o);
    const double xo = s.x[o], yo = s.y[o], zo = s.z[o], ro = s.radius[o];
    for (std::size_t k = row_begin;; k += PairBlock::pad) {
#pragma omp simd
      for (std::size_t u = k; u < k + PairBlock::pad; ++u) {
        b.owner[u] = io;
        b.ox[u] = xo;
        b.oy[u] = yo;
        b.oz[u] = zo;
        b.orad[u] = ro;
      }
      if (k + PairBlock::pad >= row_end) break;
    }
  }
  return o - 1;
}

// Phase 1 of a block: the pair law of pairs [0, b.m), vectorised over pairs, into b.px … b.pk;
// the sums go on from `sums`. The neighbours' centres and radii come from the state's arrays,
// which this file is compiled not to gather (kernels/CMakeLists.txt: GCC fills the lanes with
// scalar loads and inserts). Inlined by force: called out of line from accumulate_rows, the
// evaluation took 1.4× the time (bench/README.md, session 30).
[[gnu::always_inline]] inline void block_law(PairBlock& b, const std::int32_t* bj, const SphereState& s, ForceSums& sums) {
  const double scale = s.scale, inv_rc3 = inverse_cube(s.contact_radius);
  const double *x = s.x.data(), *y = s.y.data(), *z = s.z.data(), *radius = s.radius.data();
  const double *ox = b.ox, *oy = b.oy, *oz = b.oz, *orad = b.orad;
  double *px = b.px, *py = b.py, *pz = b.pz, *pk = b.pk;
  double energy = sums.energy, max_overlap = sums.max_overlap, force2 = sums.pair_force2;
  const std::size_t m = b.m;
#pragma omp simd reduction(+ : energy, force2) reduction(max : max_overlap) aligned(ox, oy, oz, orad, px, py, pz, pk : 64)
  for (std::size_t k = 0; k < m; ++k) {
    const std::int32_t j = bj[k];
    const PairForce q = overlap_pair(ox[k] - x[j], oy[k] - y[j], oz[k] - z[j], scale * (orad[k] + radius[j]), pair_weight(orad[k], radius[j], inv_rc3));
    energy += q.energy;
    max_overlap = std::max(max_overlap, q.delta);
    force2 += q.f * q.f;
    px[k] = q.fx;
    py[k] = q.fy;
    pz[k] = q.fz;
    pk[k] = q.stiffness;
  }
  sums = {energy, max_overlap, force2};  // ForceSums' order: energy, max_overlap, pair_force2
}

}  // namespace

ForceSums ForceField::compute(const SphereState& s, const NeighbourList& list, int threads) {
  const std::size_t n = s.size();
  size_buffers(list, n, threads);
  part_.resize(static_cast<std::size_t>(threads));
  double clock[4] = {0, 0, 0, 0};  // thread 0's phase boundaries, when timed
  const bool timed = times_ != nullptr;
#pragma omp parallel num_threads(threads)
  {
    const int t = omp_get_thread_num();
    if (timed && t == 0) clock[0] = thread_cpu_seconds();
    // Each thread zeroes its own spheres of the output, which no other thread writes (their
    // buffers were zeroed by the last reduction): nothing is shared before the pairs.
    zero_own(list, t);
    if (timed && t == 0) clock[1] = thread_cpu_seconds();
    part_[static_cast<std::size_t>(t)] = accumulate(s, list, t);
    if (timed && t == 0) clock[2] = thread_cpu_seconds();
#pragma omp barrier
    if (timed && t == 0) clock[3] = thread_cpu_seconds();
    if (threads > 1) reduce_buffers(list, t, threads);
  }
  if (timed) record_phases(clock, thread_cpu_seconds());
  ForceSums total;
  for (const auto& p : part_) {
    total.energy += p.energy;
    total.max_overlap = std::max(total.max_overlap, p.max_overlap);
    total.pair_force2 += p.pair_force2;
  }
  return total;
}

void ForceField::record_phases(const double* clock, double end) {
  times_->zero += clock[1] - clock[0];
  times_->pairs += clock[2] - clock[1];
  times_->wait += clock[3] - clock[2];
  times_->reduce += end - clock[3];
  ++times_->calls;
}

void ForceField::zero_own(const NeighbourList& list, int t) {
  for (const IndexRange& r : list.ranges(t)) zero_output(r.begin, r.end);
}

void ForceField::size_buffers(const NeighbourList& list, std::size_t n, int threads) {
  if (f_.size() != n) f_.assign(n, ForceRecord{});
  const auto nt = static_cast<std::size_t>(threads);
  buffer_.resize(nt);
  block_base_.resize(nt);
  // Thread t's buffer holds the blocks of other threads' spheres its pairs reach, in block
  // order. Between evaluations every buffer is all zeros (the reduction clears what was
  // written), so handing its blocks' room to other blocks keeps it so.
  const std::size_t bs = NeighbourList::force_block, nb = list.blocks();
  for (std::size_t t = 0; t < nt; ++t) {
    const std::uint8_t* mine = list.touched(static_cast<int>(t));
    std::vector<std::uintptr_t>& base = block_base_[t];
    base.assign(nb, 0);
    const std::size_t held = static_cast<std::size_t>(std::count(mine, mine + nb, std::uint8_t{1}));
    // Growing, a fresh buffer of zeros: a resize would copy the old one's zeros into it and
    // hold both at once (at 10^6 spheres, during the quench, that was the packing's peak).
    if (held * bs > buffer_[t].capacity()) std::vector<ForceRecord>().swap(buffer_[t]);
    buffer_[t].resize(held * bs);
    std::size_t slot = 0;
    for (std::size_t blk = 0; blk < nb; ++blk)
      if (mine[blk])
        base[blk] = reinterpret_cast<std::uintptr_t>(buffer_[t].data() + slot++ * bs) - blk * bs * sizeof(ForceRecord);
  }
}

std::size_t ForceField::reduced_spheres(const NeighbourList& list, std::size_t n, int threads) {
  const std::size_t bs = NeighbourList::force_block;
  std::size_t total = 0;
  for (int t = 0; t < threads; ++t)
    for (std::size_t b = 0; b < list.blocks(); ++b)
      if (list.touched(t)[b]) total += std::min(n, (b + 1) * bs) - b * bs;
  return total;
}

// Whether neighbour j is the thread's own. A thread with one range (a sample of one level):
// j is past its owner, so own when before the range's end. Otherwise by its thread.
struct OwnByEnd {
  std::size_t end;
  bool operator()(std::size_t j) const { return j < end; }
};
struct OwnByThread {
  const std::uint16_t* thread_of;
  std::uint16_t t;
  bool operator()(std::size_t j) const { return thread_of[j] == t; }
};

ForceSums ForceField::accumulate(const SphereState& s, const NeighbourList& list, int t) {
  ForceSums sums;
  const std::vector<IndexRange>& mine = list.ranges(t);
  if (mine.size() == 1) return accumulate_rows(s, list, mine[0], t, OwnByEnd{mine[0].end}, sums);
  for (const IndexRange& rows : mine)
    sums = accumulate_rows(s, list, rows, t, OwnByThread{list.thread_of(), static_cast<std::uint16_t>(t)}, sums);
  return sums;
}

template <class Own>
ForceSums ForceField::accumulate_rows(const SphereState& s, const NeighbourList& list, IndexRange rows, int t, Own own,
                                      ForceSums sums) {
  const auto u = static_cast<std::size_t>(t);
  // The thread's own spheres are written in the output f; another thread's sphere j in the
  // record of its buffer that holds it (held).
  ForceRecord* const f = f_.data();
  const std::uintptr_t* const base = block_base_[u].data();
  // Two phases per block of pairs: (1) the pair law, vectorised over pairs (loads of the
  // neighbours only); (2) scatter of the contacts' ±F to both spheres, in order. Short lists
  // (4–5 pairs per sphere in a monodisperse packing) vectorise this way; per-sphere inner
  // loops would not.
  PairBlock b;  // on this thread's stack
  const std::size_t* offset = list.offsets().data();
  std::size_t owner = rows.begin;
  const std::size_t k_end = list.begin(rows.end);
  for (b.first = list.begin(rows.begin); b.first < k_end; b.first += PairBlock::size) {
    b.m = std::min(PairBlock::size, k_end - b.first);
    owner = fill_owners(b, owner, offset, s);
    const std::int32_t* bi = b.owner;
    const std::int32_t* bj = list.neighbours() + b.first;
    block_law(b, bj, s, sums);
    const double *px = b.px, *py = b.py, *pz = b.pz, *pk = b.pk;
    // Only the contacts are scattered: a pair apart adds ±0, and a sum started at +0 never
    // becomes −0, so no bit of any sum changes (tests/test_forces.cpp, "thread order").
    const std::size_t m = compact_contacts(pk, b.m, b.contact);
    for (std::size_t e = 0; e < m; ++e) {
      const std::size_t k = b.contact[e];
      const auto j = static_cast<std::size_t>(bj[k]);
      ForceRecord& a = f[bi[k]];  // an owner is always the thread's own
      a.fx += px[k]; a.fy += py[k]; a.fz += pz[k]; a.km += pk[k];
      ForceRecord& c = own(j) ? f[j] : *held(base, j);
      c.fx -= px[k]; c.fy -= py[k]; c.fz -= pz[k]; c.km += pk[k];
    }
  }
  return sums;
}

void ForceField::zero_output(std::size_t i0, std::size_t i1) {
  std::fill(f_.begin() + static_cast<std::ptrdiff_t>(i0), f_.begin() + static_cast<std::ptrdiff_t>(i1), ForceRecord{});
}

namespace {

// to[i] ← to[i] + from[i], from[i] ← 0, i in [0, m).
inline void add_and_clear(ForceRecord* to, ForceRecord* from, std::size_t m) {
#pragma omp simd
  for (std::size_t i = 0; i < m; ++i) {
    to[i].fx += from[i].fx;
    to[i].fy += from[i].fy;
    to[i].fz += from[i].fz;
    to[i].km += from[i].km;
  }
  std::fill(from, from + m, ForceRecord{});
}

}  // namespace

void ForceField::reduce_buffers(const NeighbourList& list, int t, int threads) {
  // Thread t's share of the blocks. Sphere i, owned by thread o, is p_o + ((p_u + p_v) + …):
  // the other threads' shares, which sit in their buffers, summed in thread order into the
  // first buffer that holds the block, then added to the output, which holds o's own share
  // (on two threads p_0 + p_1 for every sphere, as x + y = y + x bit for bit). A buffer holds
  // zeros where its thread wrote nothing (its own spheres among them), and adding zero changes
  // no bit (a sum started at +0 is never −0), so only the blocks a thread's pairs can reach are
  // read (NeighbourList::touched), and each is cleared for next time.
  const std::size_t n = f_.size(), bs = NeighbourList::force_block;
  const IndexRange r = static_range(list.blocks(), t, threads);
  for (std::size_t b = r.begin; b < r.end; ++b) {
    const std::size_t i0 = b * bs, m = std::min(n, i0 + bs) - i0;
    ForceRecord* sum = nullptr;
    for (int u = 0; u < threads; ++u) {
      if (!list.touched(u)[b]) continue;
      ForceRecord* share = held(block_base_[static_cast<std::size_t>(u)].data(), i0);
      if (sum) add_and_clear(sum, share, m);
      else sum = share;
    }
    if (sum) add_and_clear(f_.data() + i0, sum, m);
  }
}

}  // namespace resos::kernels
