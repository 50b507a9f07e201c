#include "kernels/forces.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>

#include "kernels/parallel.hpp"

namespace resos::kernels {

ForceSums ForceField::compute(const SphereState& s, const NeighbourList& list, int threads) {
  const std::size_t n = s.size();
  size_buffers(n, threads);
  std::vector<ForceSums> part(static_cast<std::size_t>(threads));
  double clock[4] = {0, 0, 0, 0};  // thread 0's phase boundaries, when timed
  const bool timed = times_ != nullptr;
#pragma omp parallel num_threads(threads)
  {
    const int t = omp_get_thread_num();
    if (timed && t == 0) clock[0] = omp_get_wtime();
    // Buffers start at zero: thread 0's is the output, the others were zeroed by the reduction.
    if (t == 0) {
      std::fill(fx_.begin(), fx_.end(), 0.0);
      std::fill(fy_.begin(), fy_.end(), 0.0);
      std::fill(fz_.begin(), fz_.end(), 0.0);
      std::fill(km_.begin(), km_.end(), 0.0);
    }
#pragma omp barrier
    if (timed && t == 0) clock[1] = omp_get_wtime();
    part[static_cast<std::size_t>(t)] = accumulate(s, list, t);
    if (timed && t == 0) clock[2] = omp_get_wtime();
#pragma omp barrier
    if (timed && t == 0) clock[3] = omp_get_wtime();
    if (threads > 1) reduce_buffers(static_range(n, t, threads), threads);
  }
  if (timed) record_phases(clock, omp_get_wtime());
  ForceSums total;
  for (const auto& p : part) {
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

void ForceField::size_buffers(std::size_t n, int threads) {
  if (fx_.size() != n) {
    fx_.assign(n, 0.0);
    fy_.assign(n, 0.0);
    fz_.assign(n, 0.0);
    km_.assign(n, 0.0);
  }
  bx_.resize(static_cast<std::size_t>(threads));
  by_.resize(static_cast<std::size_t>(threads));
  bz_.resize(static_cast<std::size_t>(threads));
  bm_.resize(static_cast<std::size_t>(threads));
  for (int t = 1; t < threads; ++t)
    if (bx_[static_cast<std::size_t>(t)].size() != n) {
      bx_[static_cast<std::size_t>(t)].assign(n, 0.0);
      by_[static_cast<std::size_t>(t)].assign(n, 0.0);
      bz_[static_cast<std::size_t>(t)].assign(n, 0.0);
      bm_[static_cast<std::size_t>(t)].assign(n, 0.0);
    }
}

ForceSums ForceField::accumulate(const SphereState& s, const NeighbourList& list, int t) {
  const auto& split = list.split();
  const std::int32_t* nb = list.neighbours();
  const double scale = s.scale;
  const double inv_rc3 = inverse_cube(s.contact_radius);
  const double* x = s.x.data();
  const double* y = s.y.data();
  const double* z = s.z.data();
  const double* rad = s.radius.data();
  double* gx = t == 0 ? fx_.data() : bx_[static_cast<std::size_t>(t)].data();
  double* gy = t == 0 ? fy_.data() : by_[static_cast<std::size_t>(t)].data();
  double* gz = t == 0 ? fz_.data() : bz_[static_cast<std::size_t>(t)].data();
  double* gm = t == 0 ? km_.data() : bm_[static_cast<std::size_t>(t)].data();
  double energy = 0, max_overlap = 0, force2 = 0;
  // Two phases per block of pairs: (1) the pair law, vectorised over pairs (gathers only);
  // (2) scatter of ±F to both spheres, in order. Short lists (4–5 pairs per sphere in a
  // monodisperse packing) vectorise this way; per-sphere inner loops would not.
  constexpr std::size_t block = 512;
  alignas(64) double px[block], py[block], pz[block], pk[block];
  alignas(64) std::int32_t bi[block];  // owners of the block's pairs, walked from the offsets
  const std::size_t* offset = list.offsets().data();
  std::size_t owner = split[static_cast<std::size_t>(t)];
  const std::size_t k_begin = list.begin(split[static_cast<std::size_t>(t)]);
  const std::size_t k_end = list.begin(split[static_cast<std::size_t>(t) + 1]);
  for (std::size_t kb = k_begin; kb < k_end; kb += block) {
    const std::size_t m = std::min(block, k_end - kb);
    for (std::size_t k = 0; k < m; ++k) {
      while (offset[owner + 1] <= kb + k) ++owner;
      bi[k] = static_cast<std::int32_t>(owner);
    }
    const std::int32_t* bj = nb + kb;
#pragma omp simd reduction(+ : energy, force2) reduction(max : max_overlap) aligned(px, py, pz, pk : 64)
    for (std::size_t k = 0; k < m; ++k) {
      const std::size_t i = static_cast<std::size_t>(bi[k]), j = static_cast<std::size_t>(bj[k]);
      const PairForce q = overlap_pair(x[i] - x[j], y[i] - y[j], z[i] - z[j], scale * (rad[i] + rad[j]), pair_weight(rad[i], rad[j], inv_rc3));
      energy += q.energy;
      max_overlap = std::max(max_overlap, q.delta);
      force2 += q.f * q.f;
      px[k] = q.fx;
      py[k] = q.fy;
      pz[k] = q.fz;
      pk[k] = q.stiffness;
    }
    for (std::size_t k = 0; k < m; ++k) {
      const std::size_t i = static_cast<std::size_t>(bi[k]), j = static_cast<std::size_t>(bj[k]);
      gx[i] += px[k]; gy[i] += py[k]; gz[i] += pz[k];
      gx[j] -= px[k]; gy[j] -= py[k]; gz[j] -= pz[k];
      gm[i] += pk[k]; gm[j] += pk[k];
    }
  }
  ForceSums sums;
  sums.energy = energy;
  sums.max_overlap = max_overlap;
  sums.pair_force2 = force2;
  return sums;
}

void ForceField::reduce_buffers(IndexRange r, int threads) {
  // The private buffers into thread 0's in thread order, zeroed for next time.
  for (int u = 1; u < threads; ++u) {
    double* bxu = bx_[static_cast<std::size_t>(u)].data();
    double* byu = by_[static_cast<std::size_t>(u)].data();
    double* bzu = bz_[static_cast<std::size_t>(u)].data();
    double* bmu = bm_[static_cast<std::size_t>(u)].data();
#pragma omp simd
    for (std::size_t i = r.begin; i < r.end; ++i) {
      fx_[i] += bxu[i];
      fy_[i] += byu[i];
      fz_[i] += bzu[i];
      km_[i] += bmu[i];
      bmu[i] = 0.0;
      bxu[i] = 0.0;
      byu[i] = 0.0;
      bzu[i] = 0.0;
    }
  }
}

}  // namespace resos::kernels
