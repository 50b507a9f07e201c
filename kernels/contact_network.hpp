#pragma once
// The contact network of a relaxed state, to tell a jammed state from one held by force chains
// that are only in unstable balance (a column of large spheres across the periodic box, with
// the rest loose). A jammed packing has a rigid backbone: after removing rattlers (spheres
// with fewer than d + 1 = 4 contacts, repeatedly), Maxwell's count needs
// C ≥ 3·(N_b − 1) contacts among the N_b backbone spheres (isostatic, Z = 6).
#include <cstddef>

#include "kernels/neighbour_list.hpp"
#include "kernels/random.hpp"
#include "kernels/sphere_state.hpp"

namespace resos::kernels {

struct ContactNetwork {
  std::size_t contacts = 0;            // overlapping pairs
  std::size_t backbone_spheres = 0;    // N_b: spheres left after rattler removal
  std::size_t backbone_contacts = 0;   // contacts among them
  // Rigid in Maxwell's count (3(N_b − 1) constraints for 3N_b − 3 degrees of freedom, global
  // translation excluded), with 2 % slack for the slightly hypostatic states at tiny overlaps.
  bool rigid() const {
    return backbone_spheres > 0 && static_cast<double>(backbone_contacts) >= 2.8 * static_cast<double>(backbone_spheres - 1);
  }
};

// Contacts are the list's pairs with r < R_i + R_j at the current scale. On `threads` threads,
// the same counts on any number.
ContactNetwork contact_network(const SphereState& s, const NeighbourList& list, int threads = 1);

// Displaces every overlapping sphere with at most 3 contacts by a random vector of up to
// 2·R_i·√δ_i per axis (at most R_i/2): breaks the symmetry of an unstable force balance so the
// minimiser can leave the saddle.
void kick_overlapping(SphereState& s, const NeighbourList& list, SplitMix& rng);

}  // namespace resos::kernels
