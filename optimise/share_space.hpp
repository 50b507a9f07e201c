#pragma once
// The space an optimisation searches (docs/optimise.md, "Share space"): the shares of the varied
// components, as percent of the mixture. The components not varied either keep their shares
// (`fixed`) or form one more member, "the rest", whose share is free and whose components keep
// their ratio to each other. The members' shares always sum to `total` = 100 − the fixed shares,
// so a point has members − 1 degrees of freedom: a segment for two members, a triangle for three.
#include <string>
#include <utility>
#include <vector>

#include "resos/mixture.hpp"

namespace resos::optimise {

// A point of the space: one share per member, percent of the mixture, Σ = ShareSpace::total.
using Shares = std::vector<double>;

struct ShareBounds {
  double lo = 0, hi = 100;  // percent of the mixture
};

struct ShareMember {
  std::string name;                // the component's name, or "rest (A + B)"
  std::vector<int> components;     // indices into Mixture::components
  std::vector<double> ratio;       // each component's part of the member's share (Σ = 1)
  ShareBounds bounds;
};

struct ShareSpace {
  std::vector<ShareMember> members;
  std::vector<double> fixed;       // per component: its share when it is in no member (else 0)
  double total = 100;              // Σ of the members' shares
  int dimension() const { return static_cast<int>(members.size()) - 1; }
};

// What the command line asks for; every problem is std::invalid_argument naming the option.
struct ShareSpaceRequest {
  std::vector<std::string> vary;   // component names; empty: every component
  std::vector<std::pair<std::string, ShareBounds>> bounds;  // NAME → LO:HI
  bool fixed = false;              // the components not varied keep their shares
};

// The space of `mixture` for `request`. Throws std::invalid_argument: an unknown or repeated
// name (--vary / --bounds), fewer than two varied components (--vary), a bound outside 0–100 or
// lo > hi (--bounds), bounds that cannot sum to the members' total (--bounds).
ShareSpace make_share_space(const Mixture& mixture, const ShareSpaceRequest& request);

// "A=10:40" → (A, {10, 40}); throws std::invalid_argument naming --bounds.
std::pair<std::string, ShareBounds> parse_bounds(const std::string& text);

// The mixture with the members' shares given (components of zero share kept, at 0). Inline: the
// JSON writer of io/ uses it.
inline Mixture with_shares(const Mixture& mixture, const ShareSpace& space, const Shares& shares) {
  Mixture out = mixture;
  for (std::size_t c = 0; c < out.components.size(); ++c) out.components[c].share = space.fixed[c];
  for (std::size_t k = 0; k < space.members.size(); ++k)
    for (std::size_t j = 0; j < space.members[k].components.size(); ++j)
      out.components[static_cast<std::size_t>(space.members[k].components[j])].share = shares[k] * space.members[k].ratio[j];
  return out;
}
// The same without its zero-share components: what the estimate and the models are given.
Mixture candidate_mixture(const Mixture& mixture, const ShareSpace& space, const Shares& shares);

// The members' shares of the mixture as it is (the file's proportions).
Shares current_shares(const Mixture& mixture, const ShareSpace& space);

// Every point whose shares are whole multiples of total/steps and lie within the bounds.
std::vector<Shares> lattice(const ShareSpace& space, int steps);
// The finest step count (of at most 100) whose lattice has at most `max_points` points.
int lattice_steps(const ShareSpace& space, std::size_t max_points = 50000);

bool within_bounds(const ShareSpace& space, const Shares& shares, double tolerance = 1e-9);
// Largest difference of one member's share (percent).
double distance(const Shares& a, const Shares& b);

}  // namespace resos::optimise
