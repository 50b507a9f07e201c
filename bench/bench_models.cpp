// bench_models: the analytical models for the six glass-bead mixtures of data/validation/, beside the
// measured packing densities, for K = 4.1, 9 and ∞. Reads the CSVs directly (no mixture files).
//
//   build-models/bench/bench_models [VALIDATION_DIR]     (default: data/validation of the tree)
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "models/models.hpp"

namespace {

// Rows of a CSV without '#' comments and without its header line.
std::vector<std::vector<std::string>> read_csv(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error("cannot open " + file.string());
  std::vector<std::vector<std::string>> rows;
  std::string line;
  bool header = true;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (header) {
      header = false;
      continue;
    }
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    rows.push_back(cells);
  }
  return rows;
}

}  // namespace

int main(int argc, char** argv) {
  const std::filesystem::path dir =
      argc > 1 ? std::filesystem::path(argv[1]) : std::filesystem::path(__FILE__).parent_path() / "../data/validation";
  try {
    std::map<double, double> eigen;  // diameter → measured eigen-density
    for (const auto& r : read_csv(dir / "glass_beads_eigen_density.csv")) eigen[std::stod(r.at(0))] = std::stod(r.at(1));
    std::vector<std::string> order;
    std::map<std::string, std::vector<resos::models::ModelClass>> mixtures;
    for (const auto& r : read_csv(dir / "glass_beads_composition.csv")) {
      const std::string& name = r.at(0);
      if (!mixtures.count(name)) order.push_back(name);
      resos::models::ModelClass c;
      c.diameter = c.upper = std::stod(r.at(1));
      c.volume_fraction = std::stod(r.at(2)) / 100.0;  // one material: mass share = volume share
      const auto e = eigen.find(c.diameter);
      if (e == eigen.end()) throw std::runtime_error(name + ": no eigen-density for d = " + r.at(1));
      c.eigen_density = e->second;
      mixtures[name].push_back(c);
    }
    std::map<std::string, std::vector<double>> measured;  // measured, RESOS with / without boundary (%)
    for (const auto& r : read_csv(dir / "glass_beads_measured.csv"))
      measured[r.at(0)] = {std::stod(r.at(1)), std::stod(r.at(2)), std::stod(r.at(3))};

    std::printf("Glass-bead mixtures (%s): packing densities in %%, eigen-densities measured\n\n", dir.string().c_str());
    std::printf("| mixture | measured | RESOS (orig.) | CPM K=4.1 | CPM K=9 | CPM K=inf | γ (β from K=9) | LPDM | LMPM | Toufar | mod. Toufar | Toufar c→f | mod. Toufar c→f | dominant (K=9) |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (const std::string& name : order) {
      const auto& cls = mixtures[name];
      auto at = [&](double K) {
        resos::models::ModelOptions o;
        o.compaction_index = K;
        return resos::models::evaluate_models(cls, o);
      };
      const auto r41 = at(4.1), r9 = at(9.0), rinf = at(std::numeric_limits<double>::infinity());
      resos::models::ModelOptions reverse;
      reverse.toufar_order = resos::models::ModelOptions::ToufarOrder::coarse_to_fine;
      const auto rc = resos::models::evaluate_models(cls, reverse);
      const auto m = measured.find(name);
      char meas[32] = "–", resos[32] = "–";
      if (m != measured.end()) {
        std::snprintf(meas, sizeof meas, "%.2f", m->second[0]);
        std::snprintf(resos, sizeof resos, "%.2f", m->second[1]);
      }
      std::printf("| %s | %s | %s | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.3f mm |\n", name.c_str(),
                  meas, resos, 100 * r41.cpm, 100 * r9.cpm, 100 * rinf.cpm, 100 * r9.cpm_virtual, 100 * r9.lpdm, 100 * r9.lmpm,
                  100 * r9.toufar, 100 * r9.toufar_modified, 100 * rc.toufar, 100 * rc.toufar_modified,
                  r9.classes[r9.cpm_dominant].model_class.diameter);
    }
    std::printf("\nLPDM, LMPM and Toufar do not use K. γ (β from K=9): CPM virtual packing density with β_i = φ_i·(1 + 1/9).\n");
    std::printf("Toufar: successive binary combination from fine to coarse (default); c→f: from coarse to fine.\n");
    std::printf("CPM K=inf takes the eigen-densities as virtual (β_i = φ_i), so it equals the LPDM.\n");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_models: %s\n", e.what());
    return 1;
  }
  return 0;
}
