// The default setup within the d_max/L limit (resos/setup.hpp, make_setup_within_limit): when
// the default single packing cannot fit a valid box, the first m = 2 … 12 at K/N = 0.5 that
// fits is taken, with a note; otherwise the setup is make_setup's.
#include <doctest/doctest.h>

#include <string>

#include "io/mixture_file.hpp"
#include "resos/mixture.hpp"
#include "resos/setup.hpp"

using namespace resos;

namespace {

NumberDistribution example_psd(const std::string& name) {
  return number_distribution(io::read_mixture_file(std::string(RESOS_SOURCE_DIR) + "/examples/" + name));
}

bool over_limit(const Setup& s) {
  for (const FractionSetup* f : s.nonempty())
    if (f->over_limit) return true;
  return false;
}

}  // namespace

TEST_CASE("setup_limit: Fuller3 at N = 20 000 takes the first m whose samples fit, and says so") {
  const NumberDistribution psd = example_psd("fuller3.toml");
  SetupOptions o;
  o.n = 20000;
  const Setup plain = make_setup(psd, o);
  REQUIRE(plain.fractions == 1);  // N·p(τ) ≥ β: one packing, with the 10 mm beads at d_max/L 0.56
  REQUIRE(over_limit(plain));

  const Setup s = make_setup_within_limit(psd, o);
  CHECK_FALSE(over_limit(s));
  CHECK(s.fractions >= 2);
  CHECK(s.active_share == default_active_share);
  for (int m = 2; m < s.fractions; ++m) {  // every smaller m at K/N = 0.5 is over the limit
    SetupOptions t = o;
    t.fractions = m;
    t.active_share = default_active_share;
    CHECK(over_limit(make_setup(psd, t)));
  }
  REQUIRE_FALSE(s.notes.empty());
  CHECK(s.notes.back() == "the default setup (m = 1) has a sample over the d_max/L limit; took m = " + std::to_string(s.fractions) +
                              " at K/N = 0.5 instead (give --fractions, --active-share or --beta to choose)");
}

TEST_CASE("setup_limit: a default that fits, or options the user gave, are make_setup's") {
  SetupOptions o;
  o.n = 20000;
  const NumberDistribution narrow = example_psd("lognormal_0.2.toml");
  const Setup plain = make_setup(narrow, o);
  REQUIRE_FALSE(over_limit(plain));
  const Setup s = make_setup_within_limit(narrow, o);
  CHECK(s.fractions == plain.fractions);
  CHECK(s.mode == plain.mode);
  CHECK(s.notes == plain.notes);
  REQUIRE(s.fraction.size() == plain.fraction.size());
  for (std::size_t k = 0; k < s.fraction.size(); ++k) CHECK(s.fraction[k].upper == plain.fraction[k].upper);

  // m = 1 given explicitly stays m = 1, over the limit as it is.
  const NumberDistribution fuller3 = example_psd("fuller3.toml");
  o.fractions = 1;
  const Setup given = make_setup_within_limit(fuller3, o);
  CHECK(given.fractions == 1);
  CHECK(over_limit(given));
}
