// resos: packing density of particle mixtures by random close packing of hard spheres.
#include <cstdio>
#include <exception>

#include <tbb/global_control.h>
#include <omp.h>

#include <memory>

#include "app/commands.hpp"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace resos::app {

int set_thread_count(int threads) {
  // One pool in use at a time (OpenMP inside packings, oneTBB for sorting): both get the same cap.
  static std::unique_ptr<tbb::global_control> tbb_cap;
  if (threads > 0) {
    omp_set_num_threads(threads);
    tbb_cap = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                    static_cast<std::size_t>(threads));
  }
  return omp_get_max_threads();
}

const char* default_mixture_path() { return RESOS_DEFAULT_MIXTURE; }

}  // namespace resos::app

int main(int argc, char** argv) {
#if defined(__GLIBC__)
  // One malloc arena for all threads: blocks allocated on OpenMP's threads (the list build's
  // chunk buffers) otherwise sit in per-thread arenas whose free space the main thread cannot
  // reuse. Fuller3's estimate at 2·10^5 peaked 0.9 MB lower with it (bench/README.md, session 23).
  mallopt(M_ARENA_MAX, 1);
#endif
  CLI::App app{"resos: packing density of particle mixtures from their size distribution\n"
               "(RESOS hierarchical estimate over random close packings of hard spheres)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "resos 0.1.0");
  resos::app::add_setup_command(app);
  resos::app::add_estimate_command(app);
  resos::app::add_pack_command(app);
  resos::app::add_models_command(app);
  resos::app::add_optimise_command(app);
  resos::app::add_plot_command(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // One line, like every other error (docs/cli.md); `resos CMD --help` lists the options.
    std::fprintf(stderr, "resos: error: %s (see --help)\n", e.what());
    return 2;
  } catch (const resos::app::ExitStatus& e) {
    return e.status;  // the helper's own error is on stderr already
  } catch (const resos::app::Interrupted& e) {
    std::fflush(stdout);
    std::fprintf(stderr, "resos: %s\n", e.what());
    return e.status;
  } catch (const std::exception& e) {
    std::fflush(stdout);
    std::fprintf(stderr, "resos: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
