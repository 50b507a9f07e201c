#include "kernels/forces_device.hpp"

#include <omp.h>

#include <algorithm>

namespace resos::kernels {

DeviceForceField::DeviceForceField(int device, std::size_t n, int chunks, bool parallel)
    : device_(device), n_(n), chunks_(std::max(1, chunks)), parallel_(parallel),
      f_(n), partial_(static_cast<std::size_t>(chunks_) * 4, 0.0) {
  [[maybe_unused]] ForceRecord* f = f_.data();
  [[maybe_unused]] double* part = partial_.data();
  const std::size_t np = partial_.size();
#pragma omp target enter data device(device_) map(alloc : f[0:n], part[0:np])
}

DeviceForceField::~DeviceForceField() {
  release_list();
  [[maybe_unused]] ForceRecord* f = f_.data();
  [[maybe_unused]] double* part = partial_.data();
  const std::size_t n = n_, np = partial_.size();
#pragma omp target exit data device(device_) map(delete : f[0:n], part[0:np])
}

void DeviceForceField::release_list() {
  if (!listed_) return;
  const std::size_t n = n_, np = pairs_, ne = pair_of_.size();
  [[maybe_unused]] const std::int32_t *own = owner_, *nb = neighbour_;
  [[maybe_unused]] const float *xr = xr_, *yr = yr_, *zr = zr_;
  [[maybe_unused]] const std::int64_t *start = start_.data(), *pair_of = pair_of_.data();
#pragma omp target exit data device(device_) map(delete : own[0:np], nb[0:np], xr[0:n], yr[0:n], zr[0:n], \
                                                     start[0:n + 1], pair_of[0:ne])
  listed_ = false;
}

void DeviceForceField::upload_list(const NeighbourList& list) {
  release_list();
  const std::size_t n = n_, np = list.pairs();
  // The host list stores no owners; the device kernels want them per pair.
  owner_store_.resize(np);
  for (std::size_t i = 0; i < n; ++i)
    std::fill(owner_store_.begin() + static_cast<std::ptrdiff_t>(list.begin(i)), owner_store_.begin() + static_cast<std::ptrdiff_t>(list.end(i)),
              static_cast<std::int32_t>(i));
  const std::int32_t* own = owner_store_.data();
  const std::int32_t* nb = list.neighbours();
  // Full index by counting, scan, fill; filling in increasing k keeps each sphere's pairs in
  // the half list's order.
  start_.assign(n + 1, 0);
  for (std::size_t k = 0; k < np; ++k) {
    ++start_[static_cast<std::size_t>(own[k]) + 1];
    ++start_[static_cast<std::size_t>(nb[k]) + 1];
  }
  for (std::size_t i = 0; i < n; ++i) start_[i + 1] += start_[i];
  pair_of_.resize(2 * np);
  std::vector<std::int64_t> fill(start_.begin(), start_.end() - 1);
  for (std::size_t k = 0; k < np; ++k) {
    pair_of_[static_cast<std::size_t>(fill[static_cast<std::size_t>(own[k])]++)] = static_cast<std::int64_t>(k);
    pair_of_[static_cast<std::size_t>(fill[static_cast<std::size_t>(nb[k])]++)] = static_cast<std::int64_t>(k);
  }
  owner_ = own;
  neighbour_ = nb;
  pairs_ = np;
  xr_ = list.x_ref().data();
  yr_ = list.y_ref().data();
  zr_ = list.z_ref().data();
  [[maybe_unused]] const float *xr = xr_, *yr = yr_, *zr = zr_;
  [[maybe_unused]] const std::int64_t *start = start_.data(), *pair_of = pair_of_.data();
  const std::size_t ne = pair_of_.size();
#pragma omp target enter data device(device_) map(to : own[0:np], nb[0:np], xr[0:n], yr[0:n], zr[0:n], \
                                                  start[0:n + 1], pair_of[0:ne])
  listed_ = true;
}

ForceSums DeviceForceField::compute(const SphereState& s) {
  const std::size_t n = n_;
  const double scale = s.scale;
  const double inv_rc3 = inverse_cube(s.contact_radius);
  const double *x = s.x.data(), *y = s.y.data(), *z = s.z.data(), *rad = s.radius.data();
  ForceRecord* f = f_.data();
  const std::int32_t *own = owner_, *nb = neighbour_;
  const std::int64_t *start = start_.data(), *pair_of = pair_of_.data();
  // energy and Σ|f_ij|² count each pair at its owner; they only enter threshold tests (stall,
  // jamming), never the trajectory, so their summation order may differ from the CPU's.
  double energy = 0, max_overlap = 0, force2 = 0;
#pragma omp target teams distribute parallel for device(device_) if (parallel : parallel_) reduction(+ : energy, force2) reduction(max : max_overlap)
  for (std::size_t i = 0; i < n; ++i) {
    double gx = 0, gy = 0, gz = 0, gm = 0;
    for (std::int64_t e = start[i]; e < start[i + 1]; ++e) {
      const std::size_t k = static_cast<std::size_t>(pair_of[e]);
      const std::size_t a = static_cast<std::size_t>(own[k]), b = static_cast<std::size_t>(nb[k]);
      // The pair as the CPU kernel sees it, d = x_a − x_b, so that F comes out bit for bit.
      const PairForce q = overlap_pair(x[a] - x[b], y[a] - y[b], z[a] - z[b], scale * (rad[a] + rad[b]), pair_weight(rad[a], rad[b], inv_rc3));
      if (a == i) {
        gx += q.fx; gy += q.fy; gz += q.fz;
        energy += q.energy;
        force2 += q.f * q.f;
      } else {
        gx -= q.fx; gy -= q.fy; gz -= q.fz;
      }
      max_overlap = std::max(max_overlap, q.delta);
      gm += q.stiffness;
    }
    f[i] = ForceRecord{gx, gy, gz, gm};
  }
  ForceSums sums;
  sums.energy = energy;
  sums.max_overlap = max_overlap;
  sums.pair_force2 = force2;
  return sums;
}

}  // namespace resos::kernels
