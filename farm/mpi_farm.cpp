#include "farm/mpi_farm.hpp"

#include <mpi.h>

#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "io/farm_json.hpp"
#include "resos/task_farm.hpp"

namespace resos::farm {
namespace {

using json = nlohmann::json;
using clock_type = std::chrono::steady_clock;

enum Tag : int {
  job_tag = 1,     // rank 0 → rank: a FarmJob
  bound_tag = 2,   // rank 0 → rank: {id, bound}; bound < 0: stop that job
  end_tag = 3,     // rank 0 → rank: the estimate is over
  result_tag = 4,  // rank → rank 0: a FarmPacking
};

void send(int rank, Tag tag, const json& j) {
  const std::string text = j.dump();
  MPI_Send(text.data(), static_cast<int>(text.size()), MPI_CHAR, rank, tag, MPI_COMM_WORLD);
}

// A message waiting from `source` (any tag), received; none if nothing is there.
std::optional<std::pair<Tag, json>> receive(int source) {
  int flag = 0;
  MPI_Status status;
  MPI_Iprobe(source, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &status);
  if (!flag) return std::nullopt;
  int size = 0;
  MPI_Get_count(&status, MPI_CHAR, &size);
  std::string text(static_cast<std::size_t>(size), '\0');
  MPI_Recv(text.data(), size, MPI_CHAR, status.MPI_SOURCE, status.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
  json j = text.empty() ? json() : json::parse(text);
  if (status.MPI_TAG == result_tag) j["source"] = status.MPI_SOURCE;
  return std::pair{static_cast<Tag>(status.MPI_TAG), std::move(j)};
}

void idle() { std::this_thread::sleep_for(std::chrono::milliseconds(2)); }  // MPI's blocking calls would spin a core

// Rank 0's own packings, in a thread (the main thread keeps serving the other ranks).
class LocalRank {
 public:
  LocalRank(const NumberDistribution& psd, const Setup& setup, const EstimateOptions& options, Packer packer)
      : psd_(psd), setup_(setup), options_(options), packer_(std::move(packer)), thread_([this] { work(); }) {}
  ~LocalRank() {
    {
      const std::lock_guard lock(mutex_);
      quit_ = true;
    }
    wake_.notify_all();
    thread_.join();
  }
  LocalRank(const LocalRank&) = delete;
  LocalRank& operator=(const LocalRank&) = delete;

  void start(const FarmJob& job) {
    const std::lock_guard lock(mutex_);
    job_ = job, bound_ = 0.0, stop_job_ = false;
    wake_.notify_all();
  }
  void bound(double b) {
    if (b < 0) stop_job_ = true;
    else bound_ = b;
  }
  std::optional<FarmPacking> take() {
    const std::lock_guard lock(mutex_);
    return std::exchange(result_, std::nullopt);
  }

 private:
  void work() {
    for (;;) {
      FarmJob job;
      {
        std::unique_lock lock(mutex_);
        wake_.wait(lock, [&] { return quit_ || job_; });
        if (quit_) return;
        job = *std::exchange(job_, std::nullopt);
      }
      FarmPacking p = pack_farm_job(psd_, setup_, options_, job, packer_, [&](double phi) {
        const double b = bound_;
        return !stop_job_ && !quit_ && !(options_.stop && options_.stop->load()) && !(b > 0 && phi >= b);
      });
      const std::lock_guard lock(mutex_);
      result_ = std::move(p);
    }
  }

  const NumberDistribution& psd_;
  const Setup& setup_;
  const EstimateOptions& options_;
  Packer packer_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::optional<FarmJob> job_;
  std::optional<FarmPacking> result_;
  std::atomic<double> bound_{0.0};
  std::atomic<bool> stop_job_{false};
  bool quit_ = false;
  std::thread thread_;  // last: started once the rest is in place
};

// Rank 0's side of the farm: which rank runs which job, messages out and in.
class Coordinator {
 public:
  Coordinator(TaskFarm& farm, LocalRank& local, int ranks) : farm_(farm), local_(local), running_(static_cast<std::size_t>(ranks)) {}
  Coordinator(const Coordinator&) = delete;
  Coordinator& operator=(const Coordinator&) = delete;

  // One round: hand out jobs to free ranks, pass stops and bounds, take results. False: idle.
  bool round() {
    bool acted = false;
    for (int rank = 0; rank < static_cast<int>(running_.size()); ++rank) {
      if (running_[static_cast<std::size_t>(rank)]) continue;
      const std::optional<FarmJob> job = farm_.next_job();
      if (!job) break;
      running_[static_cast<std::size_t>(rank)] = job->id;
      if (rank == 0) local_.start(*job);
      else send(rank, job_tag, io::to_json(*job));
      acted = true;
    }
    for (const std::uint64_t id : farm_.take_stops()) tell(id, -1.0);
    for (const auto& [id, b] : farm_.take_bounds()) tell(id, b);
    if (auto p = local_.take()) acted = true, back(0, *p);
    while (auto message = receive(MPI_ANY_SOURCE)) {
      if (message->first != result_tag) throw std::logic_error("task farm: rank 0 got an unexpected message");
      back(message->second.at("source").get<int>(), io::farm_packing_from_json(message->second));
      acted = true;
    }
    return acted;
  }

 private:
  void tell(std::uint64_t id, double bound) {
    for (int rank = 0; rank < static_cast<int>(running_.size()); ++rank)
      if (running_[static_cast<std::size_t>(rank)] == id) {
        if (rank == 0) local_.bound(bound);
        else send(rank, bound_tag, {{"id", id}, {"bound", bound}});
      }
  }
  void back(int rank, const FarmPacking& p) {
    running_[static_cast<std::size_t>(rank)].reset();
    farm_.finished(p);
  }

  TaskFarm& farm_;
  LocalRank& local_;
  std::vector<std::optional<std::uint64_t>> running_;  // the job each rank runs
};

// What rank 0 said while a rank packs: stop this job, a bound for it, or the end.
struct Orders {
  std::uint64_t job = 0;
  double bound = 0;
  bool stop = false, end = false;
  void read() {
    while (auto message = receive(0)) {
      if (message->first == end_tag) end = stop = true;
      if (message->first == bound_tag && message->second.at("id").get<std::uint64_t>() == job) {
        const double b = message->second.at("bound").get<double>();
        if (b < 0) stop = true;
        else bound = b;
      }
      if (message->first == job_tag) throw std::logic_error("task farm: a job came while another one runs");
    }
  }
};

}  // namespace

bool launched_by_mpi() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE", "PMI_RANK"})
    if (std::getenv(name)) return true;
  return false;
}

MpiSession::MpiSession() {
  int provided = 0;
  MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
}

MpiSession::~MpiSession() { MPI_Finalize(); }

WorkersReleased::~WorkersReleased() {
  for (int rank = 1; rank < ranks_; ++rank) send(rank, end_tag, json());
}

EstimateResult farm_estimate(const NumberDistribution& psd, const Setup& setup, const EstimateOptions& options, const EstimateHooks& hooks, int ranks) {
  check_estimate_options(setup, options);
  const auto start = clock_type::now();
  EstimateFarm method(psd, setup, options, hooks);
  TaskFarm farm(method, options.repetitions, method.count(), method.initial(), ranks);
  LocalRank local(psd, setup, options, hooks.packer ? hooks.packer : default_packer());
  {
    const WorkersReleased release(ranks);  // at once when done: no rank keeps packing what is no longer needed
    Coordinator coordinator(farm, local, ranks);
    while (!farm.done()) {
      method.runner().stop_if_asked();
      if (!coordinator.round()) idle();
    }
  }
  return method.result(farm.stats(), ranks, std::chrono::duration<double>(clock_type::now() - start).count());
}

void serve_packings(const NumberDistribution& psd, const Setup& setup, const EstimateOptions& options) {
  const Packer packer = default_packer();
  for (;;) {
    const auto message = receive(0);
    if (!message) {
      if (options.stop && options.stop->load()) return;
      idle();
      continue;
    }
    if (message->first == end_tag) return;
    if (message->first != job_tag) continue;  // a bound or stop for a job already sent back
    Orders orders;
    const FarmJob job = io::farm_job_from_json(message->second);
    orders.job = job.id;
    const FarmPacking p = pack_farm_job(psd, setup, options, job, packer, [&](double phi) {
      orders.read();
      return !orders.stop && !(options.stop && options.stop->load()) && !(orders.bound > 0 && phi >= orders.bound);
    });
    if (orders.end) return;
    send(0, result_tag, io::to_json(p));
  }
}

}  // namespace resos::farm
