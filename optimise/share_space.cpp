#include "optimise/share_space.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace resos::optimise {
namespace {

std::string str(double x) {
  std::ostringstream s;
  s.precision(6);
  s << x;
  return s.str();
}

std::string known_names(const Mixture& mixture) {
  std::string out;
  for (const Component& c : mixture.components) out += (out.empty() ? "" : ", ") + ("\"" + c.name + "\"");
  return out;
}

int component_index(const Mixture& mixture, const std::string& name, const char* option) {
  for (std::size_t c = 0; c < mixture.components.size(); ++c)
    if (mixture.components[c].name == name) return static_cast<int>(c);
  throw std::invalid_argument(std::string(option) + " " + name + ": the mixture has no component of that name (it has " + known_names(mixture) + ")");
}

// The member of the components not varied, in their ratio; none if they hold no share.
void add_rest(ShareSpace& space, const Mixture& mixture, const std::vector<bool>& varied) {
  ShareMember rest;
  double sum = 0;
  for (std::size_t c = 0; c < varied.size(); ++c)
    if (!varied[c]) rest.components.push_back(static_cast<int>(c)), sum += mixture.components[c].share;
  if (rest.components.empty() || !(sum > 0)) return;
  rest.name = "rest (";
  for (std::size_t k = 0; k < rest.components.size(); ++k) {
    const Component& c = mixture.components[static_cast<std::size_t>(rest.components[k])];
    rest.name += (k ? " + " : "") + c.name;
    rest.ratio.push_back(c.share / sum);
  }
  rest.name += ")";
  space.members.push_back(rest);
}

void apply_bounds(ShareSpace& space, const Mixture& mixture, const ShareSpaceRequest& request) {
  std::vector<bool> bounded(space.members.size(), false);
  for (const auto& [name, b] : request.bounds) {
    const int c = component_index(mixture, name, "--bounds");
    auto m = std::find_if(space.members.begin(), space.members.end(), [c](const ShareMember& s) { return s.components.size() == 1 && s.components[0] == c; });
    if (m == space.members.end()) throw std::invalid_argument("--bounds " + name + ": the component is not varied (add it to --vary)");
    const std::size_t k = static_cast<std::size_t>(m - space.members.begin());
    if (bounded[k]) throw std::invalid_argument("--bounds " + name + ": given twice");
    bounded[k] = true;
    m->bounds = b;
  }
  double lo = 0, hi = 0;
  for (const ShareMember& m : space.members) lo += m.bounds.lo, hi += std::min(m.bounds.hi, space.total);
  if (lo > space.total + 1e-9 || hi < space.total - 1e-9)
    throw std::invalid_argument("--bounds: the varied shares cannot sum to " + str(space.total) + " % (the lower bounds sum to " + str(lo) +
                                " %, the upper ones to " + str(hi) + " %)");
}

}  // namespace

std::pair<std::string, ShareBounds> parse_bounds(const std::string& text) {
  const std::size_t eq = text.rfind('=');
  const std::size_t colon = text.rfind(':');
  const std::string form = "--bounds " + text + ": ";
  if (eq == std::string::npos || colon == std::string::npos || colon < eq || eq == 0)
    throw std::invalid_argument(form + "give NAME=LO:HI, percent of the mixture (e.g. cement=10:40)");
  auto number = [&](const std::string& s) {
    std::size_t used = 0;
    double x = 0;
    try {
      x = std::stod(s, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (s.empty() || used != s.size() || !std::isfinite(x)) throw std::invalid_argument(form + "'" + s + "' is not a number: give NAME=LO:HI");
    return x;
  };
  ShareBounds b{number(text.substr(eq + 1, colon - eq - 1)), number(text.substr(colon + 1))};
  if (b.lo < 0 || b.hi > 100) throw std::invalid_argument(form + "a bound must lie within 0–100 %");
  if (b.lo > b.hi) throw std::invalid_argument(form + "the lower bound exceeds the upper one");
  return {text.substr(0, eq), b};
}

ShareSpace make_share_space(const Mixture& mixture, const ShareSpaceRequest& request) {
  const std::size_t n = mixture.components.size();
  std::vector<bool> varied(n, request.vary.empty());
  for (const std::string& name : request.vary) {
    const auto c = static_cast<std::size_t>(component_index(mixture, name, "--vary"));
    if (varied[c]) throw std::invalid_argument("--vary " + name + ": named twice");
    varied[c] = true;
  }
  if (std::count(varied.begin(), varied.end(), true) < 2)
    throw std::invalid_argument("--vary: at least two components must vary (the mixture has " + std::to_string(n) + ": " + known_names(mixture) + ")");
  ShareSpace space;
  space.fixed.assign(n, 0.0);
  for (std::size_t c = 0; c < n; ++c) {
    if (varied[c]) {
      space.members.push_back({mixture.components[c].name, {static_cast<int>(c)}, {1.0}, {}});
    } else if (request.fixed) {
      space.fixed[c] = mixture.components[c].share;
      space.total -= mixture.components[c].share;
    }
  }
  if (!request.fixed) add_rest(space, mixture, varied);
  if (!(space.total > 0)) throw std::invalid_argument("--fixed: the components not varied hold the whole mixture; nothing is left to vary");
  apply_bounds(space, mixture, request);
  return space;
}

Mixture candidate_mixture(const Mixture& mixture, const ShareSpace& space, const Shares& shares) {
  Mixture out = with_shares(mixture, space, shares);
  std::erase_if(out.components, [](const Component& c) { return !(c.share > 0); });
  return out;
}

Shares current_shares(const Mixture& mixture, const ShareSpace& space) {
  Shares s;
  for (const ShareMember& m : space.members) {
    double sum = 0;
    for (int c : m.components) sum += mixture.components[static_cast<std::size_t>(c)].share;
    s.push_back(sum);
  }
  return s;
}

bool within_bounds(const ShareSpace& space, const Shares& shares, double tolerance) {
  for (std::size_t k = 0; k < shares.size(); ++k)
    if (shares[k] < space.members[k].bounds.lo - tolerance || shares[k] > space.members[k].bounds.hi + tolerance) return false;
  return true;
}

double distance(const Shares& a, const Shares& b) {
  double d = 0;
  for (std::size_t k = 0; k < a.size(); ++k) d = std::max(d, std::abs(a[k] - b[k]));
  return d;
}

std::vector<Shares> lattice(const ShareSpace& space, int steps) {
  const std::size_t m = space.members.size();
  std::vector<Shares> out;
  std::vector<int> count(m, 0);
  const double unit = space.total / steps;
  // Every composition of `steps` into m parts, the last part taking what is left.
  auto visit = [&](auto&& self, std::size_t k, int left) -> void {
    if (k + 1 == m) {
      count[k] = left;
      Shares s(m);
      for (std::size_t j = 0; j < m; ++j) s[j] = count[j] * unit;
      if (within_bounds(space, s, 1e-9 * space.total)) out.push_back(s);
      return;
    }
    for (int c = 0; c <= left; ++c) count[k] = c, self(self, k + 1, left - c);
  };
  visit(visit, 0, steps);
  return out;
}

int lattice_steps(const ShareSpace& space, std::size_t max_points) {
  const int m = static_cast<int>(space.members.size());
  for (int steps : {100, 50, 40, 25, 20, 10, 5, 4, 2, 1}) {
    double points = 1;  // C(steps + m − 1, m − 1)
    for (int j = 1; j < m; ++j) points = points * (steps + j) / j;
    if (points <= static_cast<double>(max_points)) return steps;
  }
  return 1;
}

}  // namespace resos::optimise
