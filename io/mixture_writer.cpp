#include "io/mixture_writer.hpp"

#include <charconv>
#include <cstdio>
#include <sstream>
#include <vector>

#include "io/atomic_file.hpp"

namespace resos::io {
namespace {

// The shortest text that reads back as the same double.
std::string number(double x) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, x);
  std::string s(buf, r.ptr);
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";  // a TOML float
  return s;
}

std::string quoted(const std::string& text) {
  std::string out = "\"";
  for (const char ch : text) {
    const auto c = static_cast<unsigned char>(ch);
    if (ch == '"' || ch == '\\') {
      out += '\\', out += ch;
    } else if (c < 0x20 || c == 0x7f) {
      char esc[8];
      std::snprintf(esc, sizeof esc, "\\u%04x", c);
      out += esc;
    } else {
      out += ch;
    }
  }
  return out + "\"";
}

std::string list(const std::vector<double>& values) {
  std::string out = "[";
  for (std::size_t k = 0; k < values.size(); ++k) out += (k ? ", " : "") + number(values[k]);
  return out + "]";
}

// The keys of one PSD form, in the reader's names.
std::string psd_keys(const PsdSpec& p) {
  std::ostringstream s;
  s << "type = " << quoted(to_string(p.law)) << ", basis = " << quoted(to_string(p.basis));
  switch (p.law) {
    case PsdLaw::discrete:
      s << ", diameters = " << list(p.diameters) << ", shares = " << list(p.shares);
      if (!p.eigen_densities.empty()) s << ", eigen_densities = " << list(p.eigen_densities);
      return s.str();
    case PsdLaw::sieve:
      s << ", sizes = " << list(p.sizes) << ", passing = " << list(p.passing);
      if (p.d_min > 0) s << ", d_min = " << number(p.d_min);
      return s.str();
    case PsdLaw::rrsb: s << ", d_prime = " << number(p.d_prime) << ", n = " << number(p.n); break;
    case PsdLaw::lognormal: s << ", median = " << number(p.median) << ", sigma = " << number(p.sigma); break;
    case PsdLaw::andreasen:
    case PsdLaw::funk_dinger: s << ", q = " << number(p.q); break;
  }
  if (p.d_min > 0) s << ", d_min = " << number(p.d_min);
  s << ", d_max = " << number(p.d_max);
  if (p.classes_per_decade > 0) s << ", classes_per_decade = " << p.classes_per_decade;
  return s.str();
}

}  // namespace

std::string mixture_toml(const Mixture& mixture, const std::string& comment) {
  std::ostringstream s;
  std::istringstream lines(comment);
  for (std::string line; std::getline(lines, line);) s << "# " << line << "\n";
  if (!comment.empty()) s << "\n";
  s << "name = " << quoted(mixture.name) << "\n";
  s << "unit = " << quoted(mixture.unit) << "\n";
  s << "share_basis = " << quoted(to_string(mixture.share_basis)) << "\n";
  s << "classes_per_decade = " << mixture.classes_per_decade << "\n";
  for (const Component& c : mixture.components) {
    s << "\n[[component]]\nname = " << quoted(c.name) << "\n";
    if (c.density) s << "density = " << number(*c.density) << "\n";
    s << "share = " << number(c.share) << "\n";
    if (c.eigen_density) s << "eigen_density = " << number(*c.eigen_density) << "\n";
    s << "psd = { " << psd_keys(c.psd) << " }\n";
  }
  return s.str();
}

void write_mixture_file(const std::filesystem::path& path, const Mixture& mixture, const std::string& comment) {
  write_text_atomically(path, mixture_toml(mixture, comment));
}

}  // namespace resos::io
