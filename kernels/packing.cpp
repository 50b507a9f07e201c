// pack(): the phases of the jamming protocol (protocol.hpp) and the independent check.
#include "kernels/packing.hpp"

#include <algorithm>
#include <chrono>
#include <stdexcept>
#include <string>

#include "kernels/protocol.hpp"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace resos::kernels {

namespace {

using Clock = std::chrono::steady_clock;

// Step 4's check: the independent pass must find every overlap within the tolerance.
void verify(Packing& out, std::span<const double> diameters, const PackingOptions& options) {
  out.max_relative_overlap = std::max(0.0, max_relative_overlap(out.x, out.y, out.z, diameters, out.box_length));
  if (out.max_relative_overlap > options.max_relative_overlap * (1 + 1e-9))
    throw std::runtime_error("packing engine: independent check found overlap " + format_number(out.max_relative_overlap) +
                             " above the tolerance " + format_number(options.max_relative_overlap));
  const double dmax_over_l = *std::max_element(diameters.begin(), diameters.end()) / out.box_length;
  if (dmax_over_l > 0.25)
    out.warnings.push_back("d_max/L = " + format_number(dmax_over_l) + " > 0.25: finite-size effects on the density are likely");
}

// The engine's and the check's arrays are freed, but glibc keeps most of them in its heaps (its
// mmap threshold rises to the largest block freed, up to 32 MB): hand the free pages back, so
// that the next packing (an estimate's next fraction) does not stack its peak on this one's.
void return_freed_memory() {
#if defined(__GLIBC__)
  malloc_trim(0);
#endif
}

}  // namespace

void apply_accuracy(PackingOptions& options, Accuracy accuracy) {
  const PackingOptions defaults;
  switch (accuracy) {
    case Accuracy::fast:
      options.refine_step = 0;
      options.quench_steps = defaults.quench_steps;
      options.density_tolerance = defaults.density_tolerance;
      options.anneal_decay = defaults.anneal_decay;
      break;
    case Accuracy::standard:
      options.refine_step = defaults.refine_step;
      options.quench_steps = defaults.quench_steps;
      options.density_tolerance = defaults.density_tolerance;
      options.refine_budget = defaults.refine_budget;
      options.anneal_decay = defaults.anneal_decay;
      break;
    case Accuracy::fine:
      options.refine_step = 1e-3;
      options.quench_steps = 3000;
      options.density_tolerance = 1e-4;
      options.refine_budget = 4000;
      options.anneal_decay = 0.9998;
      break;
  }
}

Packing pack(std::span<const double> diameters, const PackingOptions& options) {
  const auto t0 = Clock::now();
  Packing out;
  {
    JammingProtocol run(diameters, options);  // validate and prepare (docs/engine.md, "Protocol")
    run.quench();                             // 1.
    run.grow();                               // 2.
    run.refine();                             // 3.
    out = run.release();                      // 4.
  }
  verify(out, diameters, options);
  return_freed_memory();
  out.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return out;
}

}  // namespace resos::kernels
