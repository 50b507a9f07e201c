// Contact network of a state (kernels/contact_network.hpp): rattler peeling, Maxwell's count,
// and the kick that moves spheres off unstable force balances.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "kernels/contact_network.hpp"
#include "kernels/neighbour_list.hpp"
#include "test_states.hpp"

using namespace resos::kernels;
using resos_test::random_state_at;

namespace {

// k × k × k simple cubic lattice in the unit cube, spacing 1/k, radius r (overlap when 2r > 1/k).
SphereState cubic_lattice(int k, double r) {
  SphereState s;
  s.resize(static_cast<std::size_t>(k * k * k));
  std::size_t n = 0;
  for (int a = 0; a < k; ++a)
    for (int b = 0; b < k; ++b)
      for (int c = 0; c < k; ++c, ++n) {
        s.x[n] = (a + 0.5) / k; s.y[n] = (b + 0.5) / k; s.z[n] = (c + 0.5) / k;
        s.radius[n] = r;
        s.id[n] = static_cast<std::int32_t>(n);
      }
  s.scale = 1.0;
  return s;
}

// Four spheres in a row along x, spacing 0.25 = L/4, each pressed against its two neighbours
// through the periodic boundary: in force balance, but with 2 contacts each.
SphereState periodic_column() {
  SphereState s;
  s.resize(4);
  for (std::size_t i = 0; i < 4; ++i) {
    s.x[i] = 0.125 + 0.25 * static_cast<double>(i); s.y[i] = 0.5; s.z[i] = 0.5;
    s.radius[i] = 0.126;
    s.id[i] = static_cast<std::int32_t>(i);
  }
  s.scale = 1.0;
  return s;
}

struct Listed {
  SphereState s;
  std::vector<GridLevel> levels;
  NeighbourList list{0.2};
  explicit Listed(SphereState state) : s(std::move(state)) {
    levels = make_levels(s.radius);
    list.build(s, levels, 1);
  }
};

}  // namespace

TEST_CASE("contact network: a compressed cubic lattice is a rigid backbone with Z = 6") {
  Listed w(cubic_lattice(4, 0.126));  // spacing 0.25 < σ = 0.252: the 6 nearest neighbours overlap
  const ContactNetwork net = contact_network(w.s, w.list);
  CHECK(net.contacts == 64 * 6 / 2);
  CHECK(net.backbone_spheres == 64);
  CHECK(net.backbone_contacts == 192);
  CHECK(net.rigid());
}

TEST_CASE("contact network: a column across the periodic box is peeled away (not rigid)") {
  Listed w(periodic_column());
  const ContactNetwork net = contact_network(w.s, w.list);
  CHECK(net.contacts == 4);
  CHECK(net.backbone_spheres == 0);
  CHECK_FALSE(net.rigid());
}

TEST_CASE("contact network: a rattler touching the backbone is peeled, the backbone stays") {
  SphereState s = cubic_lattice(4, 0.126);
  // A small sphere between lattice sites, touching exactly one lattice sphere.
  s.x.push_back(0.125 + 0.125); s.y.push_back(0.125 + 0.125); s.z.push_back(0.125);
  s.vx.push_back(0); s.vy.push_back(0); s.vz.push_back(0);
  s.radius.push_back(0.05);
  s.id.push_back(64);
  // Nudge it towards one lattice sphere so that it overlaps that one only.
  s.x[64] -= 0.01; s.y[64] -= 0.01;
  // Radii must be sorted for the grid levels: move the small sphere to the front.
  std::rotate(s.x.rbegin(), s.x.rbegin() + 1, s.x.rend());
  std::rotate(s.y.rbegin(), s.y.rbegin() + 1, s.y.rend());
  std::rotate(s.z.rbegin(), s.z.rbegin() + 1, s.z.rend());
  std::rotate(s.radius.rbegin(), s.radius.rbegin() + 1, s.radius.rend());
  std::rotate(s.id.rbegin(), s.id.rbegin() + 1, s.id.rend());
  Listed w(std::move(s));
  const ContactNetwork net = contact_network(w.s, w.list);
  CHECK(net.contacts == 192 + 1);
  CHECK(net.backbone_spheres == 64);
  CHECK(net.backbone_contacts == 192);
  CHECK(net.rigid());
}

TEST_CASE("contact network: the kick moves overlapping spheres with at most 3 contacts, by less than R/2") {
  SphereState s = cubic_lattice(4, 0.126);  // every sphere has 6 contacts: nothing moves
  Listed lattice(s);
  SplitMix rng{7};
  const SphereState before = lattice.s;
  kick_overlapping(lattice.s, lattice.list, rng);
  CHECK(lattice.s.x == before.x);
  CHECK(lattice.s.y == before.y);
  CHECK(lattice.s.z == before.z);

  Listed column(periodic_column());
  const SphereState start = column.s;
  kick_overlapping(column.s, column.list, rng);
  for (std::size_t i = 0; i < 4; ++i) {
    const double dx = min_image(column.s.x[i] - start.x[i]), dy = min_image(column.s.y[i] - start.y[i]),
                 dz = min_image(column.s.z[i] - start.z[i]);
    const double moved = std::sqrt(dx * dx + dy * dy + dz * dz);
    CHECK(moved > 0.0);
    CHECK(moved <= 0.5 * 0.126 * std::sqrt(3.0));
    CHECK(std::isfinite(column.s.x[i]));
    CHECK(column.s.x[i] >= 0.0);
    CHECK(column.s.x[i] < 1.0);
  }
}

TEST_CASE("contact network: the same counts on 1 to 4 threads as a brute-force peeling of all pairs") {
  // 4000 random spheres of two sizes (ratio 3) at φ 0.35: a few contacts each, so that the
  // peeling removes spheres in several sweeps and leaves a backbone. The reference finds the
  // contacts among all pairs and removes spheres with fewer than 4 one sweep at a time.
  const std::size_t n = 4000;
  std::vector<double> radius(n);
  for (std::size_t i = 0; i < n; ++i) radius[i] = i < 3 * n / 4 ? 1.0 : 3.0;
  Listed w(random_state_at(radius, 0.35, 41));
  const SphereState& s = w.s;
  std::vector<std::vector<std::size_t>> touching(n);
  std::size_t contacts = 0;
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j) {
      const double dx = min_image(s.x[i] - s.x[j]), dy = min_image(s.y[i] - s.y[j]), dz = min_image(s.z[i] - s.z[j]);
      const double sigma = s.scale * (s.radius[i] + s.radius[j]);
      if (dx * dx + dy * dy + dz * dz >= sigma * sigma) continue;
      touching[i].push_back(j);
      touching[j].push_back(i);
      ++contacts;
    }
  std::vector<char> in(n, 1);
  std::size_t spheres = n, kept = contacts, sweeps = 0;
  for (bool removed = true; removed; ++sweeps) {
    std::vector<int> z(n, 0);
    kept = 0;
    for (std::size_t i = 0; i < n; ++i)
      for (const std::size_t j : touching[i])
        if (in[i] && in[j]) ++z[i], kept += j > i;
    removed = false;
    for (std::size_t i = 0; i < n; ++i)
      if (in[i] && z[i] < 4) in[i] = 0, removed = true, --spheres;
  }
  MESSAGE(contacts << " contacts; " << sweeps << " sweeps leave " << spheres << " spheres with " << kept << " contacts");
  REQUIRE(sweeps >= 3);
  REQUIRE(spheres > 0);
  REQUIRE(spheres < n / 2);
  for (const int threads : {1, 2, 3, 4}) {
    CAPTURE(threads);
    const ContactNetwork net = contact_network(w.s, w.list, threads);
    CHECK(net.contacts == contacts);
    CHECK(net.backbone_spheres == spheres);
    CHECK(net.backbone_contacts == kept);
  }
}
