// libFuzzer target: mixture TOML text → the reader → the number distribution → setups. The reader
// either returns a mixture or throws InputError; a mixture it returns must give a number
// distribution (diameters increasing and positive, shares positive, summing to 1) and every setup
// either succeeds with fractions that share out exactly that, or throws std::invalid_argument.
// Anything else (another exception, a broken property, a sanitizer report) is a finding.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <string>
#include <string_view>

#include "io/mixture_file.hpp"
#include "resos/mixture.hpp"
#include "resos/setup.hpp"

namespace {

void require(bool ok, const char* property) {
  if (ok) return;
  std::fprintf(stderr, "fuzz_mixture: broken property: %s\n", property);
  std::abort();
}

void check_distribution(const resos::NumberDistribution& psd) {
  require(psd.size() > 0, "a mixture has classes");
  double total = 0.0;
  for (std::size_t k = 0; k < psd.size(); ++k) {
    require(psd.diameter[k] > 0.0 && std::isfinite(psd.diameter[k]), "diameters are positive and finite");
    require(k == 0 || psd.diameter[k] > psd.diameter[k - 1], "diameters increase");
    require(psd.probability[k] > 0.0 && std::isfinite(psd.probability[k]), "number shares are positive");
    total += psd.probability[k];
  }
  require(std::abs(total - 1.0) < 1e-9, "number shares sum to 1");
}

// One of a few setups, chosen by the text's hash so that mutations reach every mode.
resos::SetupOptions options_for(std::size_t hash, const resos::NumberDistribution& psd) {
  resos::SetupOptions o;
  const std::size_t n[] = {2, 100, 50000, 100'000'000};
  o.n = n[hash % 4];
  switch ((hash / 4) % 6) {
    case 1: o.fractions = static_cast<int>(1 + (hash / 24) % resos::max_fractions); break;
    case 2: o.fraction_per_class = true; break;
    case 3: o.equal_weight = true, o.fractions = static_cast<int>(1 + (hash / 24) % 50); break;
    case 4: o.active_share = 0.05 + 0.9 * static_cast<double>((hash / 24) % 1000) / 1000.0; break;
    case 5: o.boundaries = {std::sqrt(psd.diameter.front() * psd.largest())}; break;
    default: break;
  }
  if ((hash >> 40) % 4 == 0) o.no_boundary = true;
  return o;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  // No CSV tables: a fuzzed path could name any file of the machine (type = "csv" spelled out or
  // through a \u escape).
  if (text.find("csv") != std::string_view::npos || text.find("\\u") != std::string_view::npos || text.find("\\U") != std::string_view::npos)
    return 0;
  resos::Mixture mixture;
  try {
    mixture = resos::io::parse_mixture(text, "fuzz.toml");
  } catch (const resos::io::InputError&) {
    return 0;
  }
  const resos::NumberDistribution psd = resos::number_distribution(mixture);  // the reader promised it
  check_distribution(psd);
  const resos::SetupOptions o = options_for(std::hash<std::string_view>{}(text), psd);
  resos::Setup s;
  try {
    s = resos::make_setup(psd, o);
  } catch (const std::invalid_argument&) {
    return 0;
  }
  double total = 0.0;
  for (const resos::FractionSetup* f : s.nonempty()) {
    require(f->lower < f->upper, "a fraction's bounds increase");
    require(f->p > 0.0 && f->range_share >= f->p * (1 - 1e-12), "a fraction's window holds its share");
    require(f->expected_active >= 1.0 || f->last, "every fraction but the last holds an active sphere");
    total += f->p;
  }
  require(std::abs(total - 1.0) < 1e-9, "the fractions share out the whole distribution");
  require(s.cost.fraction_evaluations <= 2 * s.fraction.size(), "each fraction is computed at most twice");
  return 0;
}
