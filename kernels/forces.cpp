#include "kernels/forces.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <ctime>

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
// (copied along the row, so that the pair law gathers only the neighbours j), and the force on
// the owner and the contact stiffness of each pair, from the law (phase 1) to the scatter (phase 2).
struct PairBlock {
  static constexpr std::size_t size = 512;
  // Rows are written this many entries at a time: a row of up to 8 pairs (equal spheres have
  // 5.3 on average) is one 64-byte store per array of doubles (measured in bench/README.md).
  static constexpr std::size_t pad = 8;
  alignas(64) std::int32_t owner[size + pad];
  alignas(64) double ox[size + pad], oy[size + pad], oz[size + pad], orad[size + pad];
  alignas(64) double px[size], py[size], pz[size], pk[size];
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

// Where the pair law reads a neighbour j's centre and radius: the 32-byte records (one cache
// line per neighbour, whose members GCC loads into the lanes one by one with scalar loads and
// inserts), or the state's four arrays (four gathers, four lines). The same values either way,
// so the same bits. The record is read through a reference: returned by value, GCC 12 gathered
// its members in some builds (as slow as the arrays; bench/README.md, "One record per neighbour").
struct RecordLoad {
  const SphereRecord* sphere;
  const SphereRecord& operator()(std::int32_t j) const { return sphere[j]; }
};
struct ArrayLoad {
  const double *x, *y, *z, *radius;
  SphereRecord operator()(std::int32_t j) const { return {x[j], y[j], z[j], radius[j]}; }
};

// Phase 1 of a block: the pair law of pairs [0, b.m), vectorised over pairs, into b.px … b.pk;
// the sums go on from `sums`.
template <class Load>
void block_law(PairBlock& b, const std::int32_t* bj, const Load& load, double scale, double inv_rc3, ForceSums& sums) {
  const double *ox = b.ox, *oy = b.oy, *oz = b.oz, *orad = b.orad;
  double *px = b.px, *py = b.py, *pz = b.pz, *pk = b.pk;
  double energy = sums.energy, max_overlap = sums.max_overlap, force2 = sums.pair_force2;
  const std::size_t m = b.m;
#pragma omp simd reduction(+ : energy, force2) reduction(max : max_overlap) aligned(ox, oy, oz, orad, px, py, pz, pk : 64)
  for (std::size_t k = 0; k < m; ++k) {
    const auto& c = load(bj[k]);  // a reference to the record, or a temporary of the arrays' values
    const PairForce q = overlap_pair(ox[k] - c.x, oy[k] - c.y, oz[k] - c.z, scale * (orad[k] + c.r), pair_weight(orad[k], c.r, inv_rc3));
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
    copy_spheres(s, t, threads);
    // Each thread zeroes its own spheres of the output, which no other thread writes (their
    // buffers were zeroed by the last reduction); only the records' copy is shared before the pairs.
    const IndexRange own{list.split()[static_cast<std::size_t>(t)], list.split()[static_cast<std::size_t>(t) + 1]};
    zero_output(own.begin, own.end);
    if (use_records_) {
#pragma omp barrier
    }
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

void ForceField::copy_spheres(const SphereState& s, int t, int threads) {
  if (!use_records_) return;
  const IndexRange r = static_range(s.size(), t, threads);
  for (std::size_t i = r.begin; i < r.end; ++i) sphere_[i] = {s.x[i], s.y[i], s.z[i], s.radius[i]};
}

void ForceField::size_buffers(const NeighbourList& list, std::size_t n, int threads) {
  if (f_.size() != n) f_.assign(n, ForceRecord{});
  use_records_ = n <= record_limit_;
  if (use_records_) sphere_.resize(n);
  else std::vector<SphereRecord>().swap(sphere_);
  const auto nt = static_cast<std::size_t>(threads);
  if (buffer_.size() != nt) {
    buffer_.assign(nt, {});
    buffer_begin_.assign(nt, 0);
  }
  // Thread t's buffer holds the spheres past its own, from the block where they start to the
  // last block its pairs reach; the last thread's pairs reach none. Between evaluations every
  // buffer is all zeros (the reduction clears what was written), so moving its span keeps it so.
  const std::size_t bs = NeighbourList::force_block, nb = list.blocks();
  for (std::size_t t = 0; t < nt; ++t) {
    const std::uint8_t* mine = list.touched(static_cast<int>(t));
    const std::size_t first = list.split()[t + 1] / bs;
    std::size_t last = t + 1 < nt ? nb : first;
    while (last > first && !mine[last - 1]) --last;
    buffer_begin_[t] = std::min(n, first * bs);
    const std::size_t span = std::min(n, last * bs) - buffer_begin_[t];
    // Growing, a fresh buffer of zeros: a resize would copy the old one's zeros into it and
    // hold both at once (at 10^6 spheres, during the quench, that was the packing's peak).
    if (span > buffer_[t].capacity()) std::vector<ForceRecord>().swap(buffer_[t]);
    buffer_[t].resize(span);
  }
}

std::size_t ForceField::reduced_spheres(const NeighbourList& list, std::size_t n, int threads) {
  const std::size_t bs = NeighbourList::force_block;
  std::size_t total = 0;
  for (int t = 0; t + 1 < threads; ++t)
    for (std::size_t b = list.split()[static_cast<std::size_t>(t) + 1] / bs; b < list.blocks(); ++b)
      if (list.touched(t)[b]) total += std::min(n, (b + 1) * bs) - b * bs;
  return total;
}

ForceSums ForceField::accumulate(const SphereState& s, const NeighbourList& list, int t) {
  const auto u = static_cast<std::size_t>(t);
  const auto& split = list.split();
  const double scale = s.scale;
  const double inv_rc3 = inverse_cube(s.contact_radius);
  const RecordLoad records{sphere_.data()};
  const ArrayLoad arrays{s.x.data(), s.y.data(), s.z.data(), s.radius.data()};
  // The thread's own spheres, [split_t, split_t+1), are written in the output f; a neighbour j
  // past them in the buffer, as g[j]: the buffer holds the spheres from buffer_begin_[t] on, so
  // g lies that many records before it (formed as an integer: as a pointer it would point
  // outside the buffer). An index shifted at each pair instead cost 1.5 % at 2·10^5 spheres.
  ForceRecord* const f = f_.data();
  const auto at = reinterpret_cast<std::uintptr_t>(buffer_[u].data()) - buffer_begin_[u] * sizeof(ForceRecord);
  ForceRecord* const g = reinterpret_cast<ForceRecord*>(at);
  const std::size_t own_end = split[u + 1];
  ForceSums sums;
  // Two phases per block of pairs: (1) the pair law, vectorised over pairs (loads of the
  // neighbours only); (2) scatter of ±F to both spheres, in order. Short lists (4–5 pairs per
  // sphere in a monodisperse packing) vectorise this way; per-sphere inner loops would not.
  PairBlock b;  // on this thread's stack
  const std::size_t* offset = list.offsets().data();
  std::size_t owner = split[u];
  const std::size_t k_end = list.begin(split[u + 1]);
  for (b.first = list.begin(split[u]); b.first < k_end; b.first += PairBlock::size) {
    b.m = std::min(PairBlock::size, k_end - b.first);
    owner = fill_owners(b, owner, offset, s);
    const std::int32_t* bi = b.owner;
    const std::int32_t* bj = list.neighbours() + b.first;
    if (use_records_) block_law(b, bj, records, scale, inv_rc3, sums);
    else block_law(b, bj, arrays, scale, inv_rc3, sums);
    const double *px = b.px, *py = b.py, *pz = b.pz, *pk = b.pk;
    const std::size_t m = b.m;
    for (std::size_t k = 0; k < m; ++k) {
      const auto j = static_cast<std::size_t>(bj[k]);
      ForceRecord& a = f[bi[k]];  // an owner is always the thread's own
      ForceRecord& c = (j < own_end ? f : g)[j];
      a.fx += px[k]; a.fy += py[k]; a.fz += pz[k]; a.km += pk[k];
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
  // Thread t's share of the blocks. Sphere i, owned by thread o, is ((p_0 + p_1) + …) + p_o:
  // the shares of the threads below o, which sit in their buffers, summed in thread order into
  // the first buffer that holds the block, then added to the output, which holds o's own share
  // (x + y = y + x bit for bit). A buffer holds zeros where its thread wrote nothing, and
  // adding zero changes no bit (a sum started at +0 is never −0), so only the blocks a thread's
  // pairs can reach are read (NeighbourList::touched), and each is cleared for next time.
  const std::size_t n = f_.size(), bs = NeighbourList::force_block;
  const IndexRange r = static_range(list.blocks(), t, threads);
  for (std::size_t b = r.begin; b < r.end; ++b) {
    const std::size_t i0 = b * bs, m = std::min(n, i0 + bs) - i0;
    ForceRecord* sum = nullptr;
    for (int u = 0; u + 1 < threads; ++u) {
      const auto v = static_cast<std::size_t>(u);
      if (i0 < buffer_begin_[v] || i0 >= buffer_begin_[v] + buffer_[v].size() || !list.touched(u)[b]) continue;
      ForceRecord* share = buffer_[v].data() + (i0 - buffer_begin_[v]);
      if (sum) add_and_clear(sum, share, m);
      else sum = share;
    }
    if (sum) add_and_clear(f_.data() + i0, sum, m);
  }
}

}  // namespace resos::kernels
