#include "optimise/candidate.hpp"

#include <limits>
#include <stdexcept>
#include <string>
#include <system_error>

#include "io/resume_store.hpp"
#include "models/models.hpp"

namespace resos::optimise {

CpmSurrogate::CpmSurrogate(const Mixture& mixture, const ShareSpace& space, models::EigenDensitySimulator* simulator)
    : mixture_(mixture), space_(space), simulator_(simulator) {
  try {
    (void)(*this)(current_shares(mixture, space));  // fails here, before anything is packed
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string(simulator ? "the CPM surrogate: " : "--eigen file: ") + e.what() + (simulator ? "" : "; or use --eigen simulate"));
  }
}

double CpmSurrogate::operator()(const Shares& shares) const {
  std::vector<models::ModelClass> classes = models::model_classes(size_classes(candidate_mixture(mixture_, space_, shares)));
  if (simulator_) models::simulate_eigen_densities(classes, *simulator_, /*replace_all=*/true);
  models::ModelOptions mo;
  mo.compaction_index = std::numeric_limits<double>::infinity();
  return models::evaluate_models(classes, mo).cpm;
}

CandidateEstimator::CandidateEstimator(const Mixture& mixture, const ShareSpace& space, const SetupOptions& setup, const EstimateOptions& options,
                                       const EstimateHooks& hooks, const EvaluationStore* store)
    : mixture_(mixture), space_(space), setup_(setup), options_(options), hooks_(hooks), store_(store) {}

Evaluation CandidateEstimator::operator()(const Shares& shares) const {
  const NumberDistribution psd = number_distribution(candidate_mixture(mixture_, space_, shares));
  const Setup setup = make_setup_within_limit(psd, setup_);
  nlohmann::json inputs = io::resume_inputs(psd, setup, options_);
  inputs["repetitions"] = options_.repetitions;  // an evaluation, unlike a packing, depends on R
  const std::string key = io::fingerprint(inputs);
  if (store_)
    if (std::optional<Evaluation> kept = store_->load(key)) {
      kept->resumed = true;
      return *kept;
    }
  std::optional<io::ResumeStore> packings;
  EstimateHooks hooks = hooks_;
  if (store_) hooks.store = &packings.emplace(store_->packings(key), psd, setup, options_);
  const EstimateResult r = estimate(psd, setup, options_, hooks);
  Evaluation e;
  e.shares = shares;
  e.density = r.mean;
  e.standard_error = r.standard_error;
  e.seconds = r.seconds;
  e.key = key;
  if (store_) {
    store_->save(e);
    std::error_code ec;
    std::filesystem::remove_all(store_->packings(key), ec);  // the evaluation keeps what they gave
  }
  return e;
}

}  // namespace resos::optimise
