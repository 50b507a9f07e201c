#pragma once
// Device variant of ForceField (forces.hpp), and the device copy of what the minimiser needs:
// force, stiffness and scratch arrays resident on the OpenMP target device for the whole
// packing, and the current Verlet list uploaded after each (host) build.
//
// The half list's scatter (±F to both spheres) needs per-thread buffers or atomics, neither
// good on a GPU; this kernel gathers instead, from a full list derived from the half list:
// pair_of[start[i] .. start[i+1]) are the half-list pairs k that involve sphere i, in
// increasing k. Each sphere sums its own force in registers, one thread per sphere: no
// atomics, and the same order of additions as the CPU kernel at one thread (there sphere i
// receives pair k's ±F in increasing k), so both give the same bits there. Each pair's law is
// evaluated twice (once per sphere), the usual price of a race-free GPU kernel.
//
// All pointers below are host addresses of mapped arrays: target regions translate them.
#include <cstdint>
#include <vector>

#include "kernels/forces.hpp"
#include "kernels/neighbour_list.hpp"
#include "kernels/sphere_state.hpp"

namespace resos::kernels {

class DeviceForceField {
 public:
  // Maps the force arrays (n spheres) on OpenMP device `device`; `chunks` is the number of
  // ordered partial sums of the minimiser's reductions (fire_device.cpp). `parallel` false
  // runs each region's loop on one thread: on the host (initial device) a target region's
  // threads start afresh each time, milliseconds per region, so there the device kernels run
  // serially (they are a test of the device code there, not the fast path).
  DeviceForceField(int device, std::size_t n, int chunks, bool parallel);
  ~DeviceForceField();
  DeviceForceField(const DeviceForceField&) = delete;
  DeviceForceField& operator=(const DeviceForceField&) = delete;

  // Before the host list is rebuilt (its arrays may move): unmaps the previous list.
  void release_list();
  // After a host build: derives the full list and maps it with the half list and the
  // reference positions of the build.
  void upload_list(const NeighbourList& list);
  bool has_list() const { return listed_; }

  // F and the stiffness into the device arrays; the sums come back to the host. The sphere
  // arrays of `s` must be resident (DeviceResidency).
  ForceSums compute(const SphereState& s);

  int device() const { return device_; }
  int chunks() const { return chunks_; }
  bool parallel() const { return parallel_; }
  std::size_t size() const { return n_; }
  const ForceRecord* records() const { return f_.data(); }
  // Copies of one component of the host's records (tests): on the host fallback the device's own,
  // on a GPU only what was last copied back.
  std::vector<double> fx() const { return component(f_, &ForceRecord::fx); }
  std::vector<double> fy() const { return component(f_, &ForceRecord::fy); }
  std::vector<double> fz() const { return component(f_, &ForceRecord::fz); }
  std::vector<double> stiffness() const { return component(f_, &ForceRecord::km); }
  const float* x_ref() const { return xr_; }
  const float* y_ref() const { return yr_; }
  const float* z_ref() const { return zr_; }
  double* partial() { return partial_.data(); }  // chunks × 4 doubles, device scratch

 private:
  int device_;
  std::size_t n_;
  int chunks_;
  bool parallel_;
  std::vector<ForceRecord> f_;
  std::vector<double> partial_;
  // The list as mapped: the half list's arrays (owned by NeighbourList) and the full index.
  bool listed_ = false;
  std::size_t pairs_ = 0;
  const std::int32_t* owner_ = nullptr;   // owner_store_ (the device's copy of the pairs' owners)
  const std::int32_t* neighbour_ = nullptr;
  std::vector<std::int32_t> owner_store_;
  const float *xr_ = nullptr, *yr_ = nullptr, *zr_ = nullptr;
  std::vector<std::int64_t> start_, pair_of_;
};

}  // namespace resos::kernels
