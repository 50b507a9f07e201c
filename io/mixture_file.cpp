// Mixture file reader (docs/mixture-format.md). Checks every key and value before
// building the Mixture, so each problem is reported with the file, line and key it comes from.
#include "io/mixture_file.hpp"

#include <toml++/toml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>
#include <utility>
#include <vector>

namespace resos::io {

namespace {

std::string format_error(const std::string& file, int line, const std::string& key, const std::string& problem) {
  std::string out = file.empty() ? std::string("<input>") : file;
  if (line > 0) out += ":" + std::to_string(line);
  out += ": " + key + ": " + problem;
  std::replace(out.begin(), out.end(), '\n', ' ');  // one line
  return out;
}

}  // namespace

InputError::InputError(std::string file, int line, std::string key, const std::string& problem)
    : std::runtime_error(format_error(file, line, key, problem)),
      file_(std::move(file)),
      line_(line),
      key_(std::move(key)),
      problem_(problem) {}

namespace {

constexpr double share_tolerance = 0.5;  // percent: shares and curves must reach 100 within this
constexpr int max_classes_per_decade = 10000;

std::string str(double x) {
  std::ostringstream os;
  os.precision(10);
  os << x;
  return os.str();
}

std::string article(const std::string& law) { return (law == "andreasen" ? "an " : "a ") + law; }

std::string in_quotes(std::string_view s) { return "\"" + std::string(s) + "\""; }

std::string type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a floating-point number";
    case toml::node_type::boolean: return "a boolean";
    case toml::node_type::array: return "an array";
    case toml::node_type::table: return "a table";
    case toml::node_type::date: return "a date";
    case toml::node_type::time: return "a time";
    case toml::node_type::date_time: return "a date-time";
    default: return "nothing";
  }
}

int line_of(const toml::node& n) { return static_cast<int>(n.source().begin.line); }

// Edit distance, for "did you mean" on unknown keys.
std::size_t distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

std::string join(const std::vector<std::string>& words) {
  std::string out;
  for (const auto& w : words) out += (out.empty() ? "" : ", ") + w;
  return out;
}

// A list of numbers with the line of each element (for multi-line arrays).
struct Numbers {
  std::vector<double> values;
  std::vector<int> lines;
  int line = 0;
};

// Sizes strictly increasing, cumulative % passing in [0, 100], non-decreasing, ending at
// 100 within the tolerance (then rescaled to end at exactly 100).
void check_cumulative(const std::string& file, const Numbers& sizes, Numbers& passing, const std::string& size_key,
                    const std::string& passing_key) {
  auto at = [&](int line, const std::string& key, const std::string& problem) {
    throw InputError(file, std::max(line, 1), key, problem);
  };
  if (sizes.values.size() != passing.values.size())
    at(passing.line, passing_key,
       std::to_string(passing.values.size()) + " values for " + std::to_string(sizes.values.size()) + " sizes");
  for (std::size_t k = 0; k < sizes.values.size(); ++k) {
    const double s = sizes.values[k], p = passing.values[k];
    if (!(s > 0.0)) at(sizes.lines[k], size_key, "size " + str(s) + " must be positive");
    if (k > 0 && !(s > sizes.values[k - 1]))
      at(sizes.lines[k], size_key, "sizes must increase: " + str(s) + " follows " + str(sizes.values[k - 1]));
    if (!(p >= 0.0 && p <= 100.0 + share_tolerance))
      at(passing.lines[k], passing_key, "cumulative % passing " + str(p) + " is outside [0, 100]");
    if (k > 0 && p < passing.values[k - 1])
      at(passing.lines[k], passing_key,
         "cumulative % passing must not decrease: " + str(p) + " follows " + str(passing.values[k - 1]) +
             " (is this % retained?)");
  }
  const double last = passing.values.back();
  if (std::abs(last - 100.0) > share_tolerance)
    at(passing.lines.back(), passing_key,
       "the cumulative curve must end at 100 % passing (within " + str(share_tolerance) + "), ends at " + str(last));
  for (double& p : passing.values) p *= 100.0 / last;
  passing.values.back() = 100.0;
}


class Parser {
 public:
  Parser(std::string file, std::filesystem::path base_dir) : file_(std::move(file)), base_dir_(std::move(base_dir)) {}

  Mixture parse(std::string_view text);

 private:
  std::string file_;
  std::filesystem::path base_dir_;

  [[noreturn]] void fail(int line, const std::string& key, const std::string& problem) const {
    throw InputError(file_, std::max(line, 1), key, problem);
  }

  void check_keys(const toml::table& t, const std::string& prefix, const std::vector<std::string>& allowed,
                  const std::string& where) const {
    for (auto&& [k, v] : t) {
      const std::string name(k.str());
      if (std::find(allowed.begin(), allowed.end(), name) != allowed.end()) continue;
      std::string hint;
      for (const auto& a : allowed)
        if (const std::size_t d = distance(name, a); d <= 2 && d < std::min(name.size(), a.size()) / 2 + 1) { hint = "; did you mean " + in_quotes(a) + "?"; break; }
      const int line = k.source().begin.line > 0 ? static_cast<int>(k.source().begin.line) : line_of(v);
      fail(line, prefix + name, "unknown key " + where + hint + " (allowed: " + join(allowed) + ")");
    }
  }

  double number(const toml::node& n, const std::string& key) const {
    if (!n.is_number()) fail(line_of(n), key, "expected a number, got " + type_name(n));
    const double x = n.value<double>().value_or(std::nan(""));
    if (!std::isfinite(x)) fail(line_of(n), key, "must be a finite number, got " + str(x));
    return x;
  }
  double positive(const toml::node& n, const std::string& key) const {
    const double x = number(n, key);
    if (!(x > 0.0)) fail(line_of(n), key, "must be positive, got " + str(x));
    return x;
  }
  double non_negative(const toml::node& n, const std::string& key) const {
    const double x = number(n, key);
    if (x < 0.0) fail(line_of(n), key, "must not be negative, got " + str(x));
    return x;
  }
  double fraction_open(const toml::node& n, const std::string& key) const {
    const double x = number(n, key);
    if (!(x > 0.0 && x < 1.0)) fail(line_of(n), key, "a packing density must lie in (0, 1), got " + str(x));
    return x;
  }
  std::string string(const toml::node& n, const std::string& key) const {
    if (!n.is_string()) fail(line_of(n), key, "expected a string, got " + type_name(n));
    return *n.value<std::string>();
  }
  int classes_per_decade(const toml::node& n, const std::string& key) const {
    const double x = number(n, key);
    if (x != std::floor(x)) fail(line_of(n), key, "expected a whole number, got " + str(x));
    if (x < 1 || x > max_classes_per_decade)
      fail(line_of(n), key, "must lie in 1.." + std::to_string(max_classes_per_decade) + ", got " + str(x));
    return static_cast<int>(x);
  }
  // An array of finite numbers; `check` = 'p' positive, 'n' non-negative, 'e' in (0, 1).
  Numbers numbers(const toml::node& n, const std::string& key, char check) const {
    const toml::array* a = n.as_array();
    if (!a) fail(line_of(n), key, "expected an array of numbers, got " + type_name(n));
    if (a->empty()) fail(line_of(n), key, "is empty");
    Numbers out;
    out.line = line_of(n);
    for (std::size_t i = 0; i < a->size(); ++i) {
      const toml::node& e = *a->get(i);
      const std::string ek = key + "[" + std::to_string(i + 1) + "]";
      const double x = check == 'p' ? positive(e, ek) : check == 'e' ? fraction_open(e, ek) : non_negative(e, ek);
      out.values.push_back(x);
      out.lines.push_back(line_of(e) > 0 ? line_of(e) : out.line);
    }
    return out;
  }

  void check_shares_sum(const Numbers& s, const std::string& key, const std::string& what) const {
    double sum = 0.0;
    for (double x : s.values) sum += x;
    if (std::abs(sum - 100.0) > share_tolerance)
      fail(s.line, key, what + " sum to " + str(sum) + " %, not 100 % (tolerance " + str(share_tolerance) + ")");
  }

  PsdSpec parse_psd(const toml::table& t, const std::string& prefix, int line) const;
  void parse_discrete(const toml::table& t, const std::string& prefix, PsdSpec& psd) const;
  void parse_sieve(const toml::table& t, const std::string& prefix, bool csv, PsdSpec& psd) const;
  void parse_law(const toml::table& t, const std::string& prefix, PsdSpec& psd) const;
  std::pair<int, std::string> locate(const toml::table& psd_table, const PsdSpec& psd, const std::string& prefix, double d) const;
  void check_number_distribution(const Mixture& m, const toml::array& components) const;
  Component parse_component(const toml::table& t, const std::string& prefix, bool single) const;
  // The top-level keys other than the components: name, unit, share_basis, classes_per_decade.
  void parse_header(const toml::table& root, Mixture& m) const;
  // The [[component]] tables into m.components; the line of each one's share.
  const toml::array& parse_components(const toml::table& root, Mixture& m, std::vector<int>& share_lines) const;
  // What holds the components together: shares summing to 100, densities for mass shares,
  // volume shares and each PSD's discretisation, reported at the key that breaks them.
  void check_components(const Mixture& m, const toml::array& components, const std::vector<int>& share_lines) const;
};

struct LawInfo {
  const char* name;
  PsdLaw law;
  std::vector<std::string> keys;      // allowed
  std::vector<std::string> required;  // besides type
};

const std::vector<LawInfo>& laws() {
  static const std::vector<LawInfo> table = {
      {"discrete", PsdLaw::discrete, {"type", "basis", "diameters", "shares", "eigen_densities"}, {"diameters", "shares"}},
      {"sieve", PsdLaw::sieve, {"type", "basis", "sizes", "passing", "d_min"}, {"sizes", "passing"}},
      {"csv", PsdLaw::sieve, {"type", "basis", "file", "d_min"}, {"file"}},
      {"rrsb", PsdLaw::rrsb, {"type", "basis", "d_prime", "n", "d_min", "d_max", "classes_per_decade"}, {"d_prime", "n", "d_min", "d_max"}},
      {"lognormal", PsdLaw::lognormal, {"type", "basis", "median", "sigma", "d_min", "d_max", "classes_per_decade"}, {"median", "sigma", "d_min", "d_max"}},
      {"andreasen", PsdLaw::andreasen, {"type", "basis", "q", "d_min", "d_max", "classes_per_decade"}, {"q", "d_max"}},
      {"funk_dinger", PsdLaw::funk_dinger, {"type", "basis", "q", "d_min", "d_max", "classes_per_decade"}, {"q", "d_min", "d_max"}},
  };
  return table;
}

ShareBasis parse_basis(const std::string& s, bool allow_number, bool& ok) {
  ok = true;
  if (s == "mass") return ShareBasis::mass;
  if (s == "volume") return ShareBasis::volume;
  if (s == "number" && allow_number) return ShareBasis::number;
  ok = false;
  return ShareBasis::mass;
}

PsdSpec Parser::parse_psd(const toml::table& t, const std::string& prefix, int line) const {
  const toml::node* type_node = t.get("type");
  if (!type_node) fail(line, prefix + "type", "missing: say which law the PSD follows (discrete, sieve, csv, rrsb, lognormal, andreasen, funk_dinger)");
  const std::string type = string(*type_node, prefix + "type");
  const LawInfo* info = nullptr;
  for (const LawInfo& l : laws())
    if (type == l.name) info = &l;
  if (!info)
    fail(line_of(*type_node), prefix + "type",
         "unknown PSD law " + in_quotes(type) + " (known: discrete, sieve, csv, rrsb, lognormal, andreasen, funk_dinger)");
  check_keys(t, prefix, info->keys, "for " + article(type) + " PSD");
  for (const std::string& r : info->required)
    if (!t.get(r)) fail(line, prefix + r, "missing: " + article(type) + " PSD needs " + join(info->required));

  PsdSpec psd;
  psd.law = info->law;
  if (const toml::node* b = t.get("basis")) {
    bool ok = false;
    psd.basis = parse_basis(string(*b, prefix + "basis"), true, ok);
    if (!ok) fail(line_of(*b), prefix + "basis", "unknown basis " + in_quotes(*b->value<std::string>()) + " (known: mass, volume, number)");
  }
  if (const toml::node* c = t.get("classes_per_decade")) psd.classes_per_decade = classes_per_decade(*c, prefix + "classes_per_decade");
  if (info->law == PsdLaw::discrete)
    parse_discrete(t, prefix, psd);
  else if (info->law == PsdLaw::sieve)
    parse_sieve(t, prefix, type == "csv", psd);
  else
    parse_law(t, prefix, psd);
  return psd;
}

void Parser::parse_discrete(const toml::table& t, const std::string& prefix, PsdSpec& psd) const {
  const Numbers d = numbers(*t.get("diameters"), prefix + "diameters", 'p');
  const Numbers s = numbers(*t.get("shares"), prefix + "shares", 'n');
  if (s.values.size() != d.values.size())
    fail(s.line, prefix + "shares", std::to_string(s.values.size()) + " shares for " + std::to_string(d.values.size()) + " diameters");
  check_shares_sum(s, prefix + "shares", "the shares of the diameters");
  psd.diameters = d.values;
  psd.shares = s.values;
  if (const toml::node* e = t.get("eigen_densities")) {
    const Numbers ed = numbers(*e, prefix + "eigen_densities", 'e');
    if (ed.values.size() != d.values.size())
      fail(ed.line, prefix + "eigen_densities", std::to_string(ed.values.size()) + " values for " + std::to_string(d.values.size()) + " diameters");
    psd.eigen_densities = ed.values;
  }
}

void Parser::parse_sieve(const toml::table& t, const std::string& prefix, bool csv, PsdSpec& psd) const {
  if (csv) {
    const toml::node& f = *t.get("file");
    std::filesystem::path path = string(f, prefix + "file");
    if (path.empty()) fail(line_of(f), prefix + "file", "is empty");
    if (path.is_relative()) path = base_dir_ / path;
    if (!std::filesystem::is_regular_file(path)) fail(line_of(f), prefix + "file", "cannot open CSV table " + in_quotes(path.string()));
    const PsdSpec table = read_psd_csv(path);
    psd.sizes = table.sizes;
    psd.passing = table.passing;
    psd.csv_file = table.csv_file;
  } else {
    const Numbers s = numbers(*t.get("sizes"), prefix + "sizes", 'p');
    Numbers p = numbers(*t.get("passing"), prefix + "passing", 'n');
    check_cumulative(file_, s, p, prefix + "sizes", prefix + "passing");
    psd.sizes = s.values;
    psd.passing = p.values;
  }
  if (const toml::node* m = t.get("d_min")) {
    psd.d_min = positive(*m, prefix + "d_min");
    if (!(psd.d_min < psd.sizes.front()))
      fail(line_of(*m), prefix + "d_min",
           "the lower end of the finest class (" + str(psd.d_min) + ") must be below the first size (" + str(psd.sizes.front()) + ")");
  }
}

void Parser::parse_law(const toml::table& t, const std::string& prefix, PsdSpec& psd) const {
  const char* law_keys[] = {"d_prime", "n", "median", "sigma", "q"};
  double* fields[] = {&psd.d_prime, &psd.n, &psd.median, &psd.sigma, &psd.q};
  for (int i = 0; i < 5; ++i)
    if (const toml::node* n = t.get(law_keys[i])) *fields[i] = positive(*n, prefix + law_keys[i]);
  const toml::node* lo = t.get("d_min");
  psd.d_max = positive(*t.get("d_max"), prefix + "d_max");
  if (lo) psd.d_min = psd.law == PsdLaw::andreasen ? non_negative(*lo, prefix + "d_min") : positive(*lo, prefix + "d_min");
  if (lo && !(psd.d_min < psd.d_max))
    fail(line_of(*lo), prefix + "d_min", "d_min (" + str(psd.d_min) + ") must be below d_max (" + str(psd.d_max) + ")");
}

// The key and line of the value that gave a class of diameter d in a component's PSD: the
// listed diameter or sieve size, the CSV file, or the nearer end of an analytic law's range.
std::pair<int, std::string> Parser::locate(const toml::table& psd_table, const PsdSpec& psd, const std::string& prefix, double d) const {
  auto element = [&](const char* key, const std::vector<double>& values) -> std::pair<int, std::string> {
    const toml::array* a = psd_table.get(key) ? psd_table.get(key)->as_array() : nullptr;
    for (std::size_t k = 0; a && k < values.size() && k < a->size(); ++k)
      if (values[k] == d) return {line_of(*a->get(k)), prefix + key + "[" + std::to_string(k + 1) + "]"};
    return {line_of(psd_table), prefix + key};
  };
  auto at_key = [&](const char* key) -> std::pair<int, std::string> {
    const toml::node* n = psd_table.get(key);
    return {n ? line_of(*n) : line_of(psd_table), prefix + key};
  };
  if (psd.law == PsdLaw::discrete) return element("diameters", psd.diameters);
  if (psd.law == PsdLaw::sieve) return psd.csv_file.empty() ? element("sizes", psd.sizes) : at_key("file");
  const bool nearer_top = !(psd.d_min > 0.0) || std::abs(std::log(d / psd.d_max)) <= std::abs(std::log(d / psd.d_min));
  return at_key(nearer_top ? "d_max" : "d_min");
}

Component Parser::parse_component(const toml::table& t, const std::string& prefix, bool single) const {
  Component c;
  c.line = std::max(line_of(t), 1);
  check_keys(t, prefix, {"name", "density", "share", "eigen_density", "psd"}, "in a [[component]]");
  if (const toml::node* n = t.get("name")) c.name = string(*n, prefix + "name");
  if (const toml::node* n = t.get("density")) c.density = positive(*n, prefix + "density");
  if (const toml::node* n = t.get("share")) {
    c.share = non_negative(*n, prefix + "share");
    if (c.share > 100.0 + share_tolerance) fail(line_of(*n), prefix + "share", "a percentage cannot exceed 100, got " + str(c.share));
  } else if (single) {
    c.share = 100.0;
  } else {
    fail(c.line, prefix + "share", "missing: every component of a mixture of several needs its share (percent)");
  }
  if (const toml::node* n = t.get("eigen_density")) c.eigen_density = fraction_open(*n, prefix + "eigen_density");
  const toml::node* psd = t.get("psd");
  if (!psd) fail(c.line, prefix + "psd", "missing: give the component's size distribution, e.g. psd = { type = \"discrete\", diameters = [1], shares = [100] }");
  const toml::table* pt = psd->as_table();
  if (!pt) fail(line_of(*psd), prefix + "psd", "expected a table such as { type = \"rrsb\", ... }, got " + type_name(*psd));
  c.psd = parse_psd(*pt, prefix + "psd.", std::max(line_of(*pt), c.line));
  return c;
}

Mixture Parser::parse(std::string_view text) {
  toml::table root;
  try {
    root = toml::parse(text, file_);
  } catch (const toml::parse_error& e) {
    fail(static_cast<int>(e.source().begin.line), "TOML syntax", std::string(e.description()));
  }
  Mixture m;
  m.source = file_;
  m.name = std::filesystem::path(file_).stem().string();
  check_keys(root, "", {"name", "unit", "share_basis", "classes_per_decade", "component"}, "at the top level");
  parse_header(root, m);
  std::vector<int> share_lines;
  const toml::array& components = parse_components(root, m, share_lines);
  check_components(m, components, share_lines);
  check_number_distribution(m, components);
  return m;
}

void Parser::parse_header(const toml::table& root, Mixture& m) const {
  if (const toml::node* n = root.get("name")) m.name = string(*n, "name");
  if (const toml::node* n = root.get("unit")) {
    const std::string u = string(*n, "unit");
    if (u == "nm" || u == "mm" || u == "um")
      m.unit = u;
    else if (u == "\u00b5m" || u == "\u03bcm")  // micro sign or Greek mu
      m.unit = "um";
    else
      fail(line_of(*n), "unit", "unknown unit " + in_quotes(u) + " (known: nm, um, mm)");
  }
  if (const toml::node* n = root.get("share_basis")) {
    bool ok = false;
    m.share_basis = parse_basis(string(*n, "share_basis"), false, ok);
    if (!ok) fail(line_of(*n), "share_basis", "unknown basis " + in_quotes(*n->value<std::string>()) + " for component shares (known: mass, volume)");
  }
  if (const toml::node* n = root.get("classes_per_decade")) m.classes_per_decade = classes_per_decade(*n, "classes_per_decade");
}

const toml::array& Parser::parse_components(const toml::table& root, Mixture& m, std::vector<int>& share_lines) const {
  const toml::node* comps = root.get("component");
  if (!comps) fail(1, "component", "the mixture has no components: add at least one [[component]] table");
  const toml::array* arr = comps->as_array();
  if (!arr || !arr->is_array_of_tables())
    fail(line_of(*comps), "component", "expected [[component]] tables, got " + type_name(*comps));
  if (arr->empty()) fail(line_of(*comps), "component", "the mixture has no components");
  const bool single = arr->size() == 1;
  for (std::size_t i = 0; i < arr->size(); ++i) {
    const toml::table& t = *arr->get(i)->as_table();
    const std::string prefix = "component[" + std::to_string(i + 1) + "].";
    Component c = parse_component(t, prefix, single);
    if (c.name.empty()) c.name = "component " + std::to_string(i + 1);
    const toml::node* s = t.get("share");
    share_lines.push_back(s ? line_of(*s) : c.line);
    m.components.push_back(std::move(c));
  }
  return *arr;
}

void Parser::check_components(const Mixture& m, const toml::array& components, const std::vector<int>& share_lines) const {
  // Component shares: percent of the mixture, summing to 100.
  double sum = 0.0;
  for (const Component& c : m.components) sum += c.share;
  if (std::abs(sum - 100.0) > share_tolerance)
    fail(share_lines.back(), "component[" + std::to_string(m.components.size()) + "].share",
         "the component shares sum to " + str(sum) + " %, not 100 % (tolerance " + str(share_tolerance) + ")");
  if (m.share_basis == ShareBasis::mass && m.components.size() > 1)
    for (std::size_t i = 0; i < m.components.size(); ++i)
      if (!m.components[i].density)
        fail(m.components[i].line, "component[" + std::to_string(i + 1) + "].density",
             "missing: the particle density (g/cm^3) is needed to convert mass shares to volume (share_basis = \"mass\")");
  try {
    (void)component_volume_shares(m);
  } catch (const std::invalid_argument& e) {
    fail(m.components.front().line, "component", e.what());
  }
  // Each PSD must discretise; anything left (e.g. a law with no mass between d_min and d_max)
  // is reported at its component's psd.
  for (std::size_t i = 0; i < m.components.size(); ++i) {
    try {
      (void)component_size_classes(m.components[i], m.classes_per_decade);
    } catch (const std::invalid_argument& e) {
      const toml::node* psd = components.get(i)->as_table()->get("psd");
      fail(psd ? line_of(*psd) : m.components[i].line, "component[" + std::to_string(i + 1) + "].psd", e.what());
    }
  }
}

// Every class must be representable in the number distribution: a diameter whose weight
// share/d³ overflows or vanishes, or a share lost to the size ratio, is an error at its key.
void Parser::check_number_distribution(const Mixture& m, const toml::array& components) const {
  try {
    (void)number_distribution(m);
  } catch (const ClassRangeError& e) {
    const auto i = static_cast<std::size_t>(e.component);
    const toml::table& psd_table = *components.get(i)->as_table()->get("psd")->as_table();
    const auto [line, key] = locate(psd_table, m.components[i].psd, "component[" + std::to_string(i + 1) + "].psd.", e.diameter);
    fail(line, key, e.what());
  }
}

// --- CSV tables --------------------------------------------------------------------------

std::string trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(" \t\r\n");
  return std::string(s.substr(b, e - b + 1));
}

std::vector<std::string> split_fields(const std::string& line) {
  std::vector<std::string> out;
  auto split_on = [&](char sep, bool decimal_comma) {
    std::size_t start = 0;
    while (true) {
      const std::size_t at = line.find(sep, start);
      std::string f = trim(std::string_view(line).substr(start, at == std::string::npos ? std::string::npos : at - start));
      if (decimal_comma) std::replace(f.begin(), f.end(), ',', '.');
      out.push_back(f);
      if (at == std::string::npos) break;
      start = at + 1;
    }
  };
  if (line.find(';') != std::string::npos) {
    split_on(';', true);
  } else if (line.find(',') != std::string::npos) {
    split_on(',', false);
  } else if (line.find('\t') != std::string::npos) {
    split_on('\t', false);
  } else {
    std::istringstream is(line);
    for (std::string f; is >> f;) out.push_back(f);
  }
  // a trailing separator ("1.5;20;") is common in instrument exports
  if (out.size() > 1 && out.back().empty()) out.pop_back();
  return out;
}

bool to_number(const std::string& f, double& x) {
  if (f.empty()) return false;
  const char* b = f.data();
  const char* e = f.data() + f.size();
  if (*b == '+') ++b;
  const auto r = std::from_chars(b, e, x);
  return r.ec == std::errc() && r.ptr == e;
}

}  // namespace

PsdSpec read_psd_csv(const std::filesystem::path& csv_file) {
  const std::string file = csv_file.string();
  std::ifstream in(csv_file);
  if (!in) throw InputError(file, 0, "file", "cannot open the CSV table");
  Numbers sizes, passing;
  std::string line;
  int n = 0;
  bool seen_data = false;
  while (std::getline(in, line)) {
    ++n;
    if (const auto hash = line.find('#'); hash != std::string::npos) line.erase(hash);
    if (n == 1 && line.size() >= 3 && line.compare(0, 3, "\xEF\xBB\xBF") == 0) line.erase(0, 3);  // UTF-8 BOM
    if (trim(line).empty()) continue;
    const std::vector<std::string> f = split_fields(line);
    double s = 0, p = 0;
    const bool numeric = f.size() >= 2 && to_number(f[0], s) && to_number(f[1], p);
    if (!seen_data && !numeric && !(f.size() >= 1 && to_number(f[0], s))) {
      seen_data = true;  // the header line (only the first non-comment line may be one)
      continue;
    }
    seen_data = true;
    if (f.size() != 2)
      throw InputError(file, n, "columns",
                       "expected 2 columns (size, cumulative % passing), found " + std::to_string(f.size()));
    if (!to_number(f[0], s)) throw InputError(file, n, "size", in_quotes(f[0]) + " is not a number");
    if (!to_number(f[1], p)) throw InputError(file, n, "passing", in_quotes(f[1]) + " is not a number");
    if (!std::isfinite(s) || !(s > 0.0)) throw InputError(file, n, "size", "must be a positive number, got " + f[0]);
    if (!std::isfinite(p) || p < 0.0) throw InputError(file, n, "passing", "must be a non-negative number, got " + f[1]);
    sizes.values.push_back(s);
    sizes.lines.push_back(n);
    passing.values.push_back(p);
    passing.lines.push_back(n);
  }
  if (sizes.values.empty()) throw InputError(file, std::max(n, 1), "size", "the table has no rows of size and % passing");
  // Instruments often list the coarsest size first: accept a strictly decreasing size column.
  bool decreasing = sizes.values.size() > 1;
  for (std::size_t k = 1; k < sizes.values.size(); ++k) decreasing = decreasing && sizes.values[k] < sizes.values[k - 1];
  if (decreasing) {
    std::reverse(sizes.values.begin(), sizes.values.end());
    std::reverse(sizes.lines.begin(), sizes.lines.end());
    std::reverse(passing.values.begin(), passing.values.end());
    std::reverse(passing.lines.begin(), passing.lines.end());
  }
  sizes.line = sizes.lines.front();
  passing.line = passing.lines.back();
  check_cumulative(file, sizes, passing, "size", "passing");
  PsdSpec psd;
  psd.law = PsdLaw::sieve;
  psd.sizes = sizes.values;
  psd.passing = passing.values;
  psd.csv_file = file;
  return psd;
}

Mixture parse_mixture(std::string_view toml_text, const std::string& source_name) {
  std::filesystem::path base = std::filesystem::path(source_name).parent_path();
  return Parser(source_name, base).parse(toml_text);
}

Mixture read_mixture_file(const std::filesystem::path& path) {
  const std::string file = path.string();
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw InputError(file, 0, "file", "is a folder, not a mixture file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(file, 0, "file", "cannot open the mixture file");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_mixture(text.str(), file);
}

}  // namespace resos::io
