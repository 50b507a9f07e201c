// resos plot: a picture of a snapshot (.h5: a cut through the box, or with --render a 3D view by
// ParaView) or of a result (.json), drawn by the scripts of plot/ (docs/cli.md, "plot").
#include <algorithm>
#include <cctype>
#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "app/commands.hpp"
#include "app/option_checks.hpp"
#include "app/python_tool.hpp"

namespace resos::app {

namespace {

namespace fs = std::filesystem;

struct PlotArgs {
  std::string file, output;
  std::optional<std::string> axis;      // x | y | z, the cut's normal (default z)
  std::optional<double> position;       // the plane's place along the axis, a share of L
  std::optional<std::string> colour;    // fraction | active
  bool render = false;
};

std::string lower_extension(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

// The picture's name: -o, else FILE with .png; its extension must be one the scripts write.
std::string output_of(const PlotArgs& a, bool png_only) {
  const std::string out = a.output.empty() ? fs::path(a.file).replace_extension(".png").string() : a.output;
  const std::string ext = lower_extension(out);
  if (ext != ".png" && (png_only || ext != ".svg"))
    throw std::invalid_argument("-o " + out + ": the picture is " + (png_only ? "a .png with --render" : "a .png or .svg"));
  if (!a.output.empty()) return out;
  io::check_output_path(out);  // -o was checked by its validator
  return out;
}

// The script's exit status is the command's (it printed its own one-line error).
void run_script(const std::string& name, const std::vector<std::string>& args) {
  const int status = run_python(plot_script(name), args);
  if (status != 0) throw ExitStatus(status);
}

void plot_snapshot(const PlotArgs& a) {
  const std::string out = output_of(a, a.render);
  std::vector<std::string> args{a.file, "-o", out, "--colour", a.colour.value_or("fraction")};
  if (a.render) {
    if (a.axis || a.position) throw std::invalid_argument("--axis and --position choose a cut; --render draws the whole box");
    run_script("render_packing.py", args);
    return;
  }
  args.insert(args.end(), {"--axis", a.axis.value_or("z"), "--position", checks::number_text(a.position.value_or(0.5))});
  run_script("snapshot_plot.py", args);
}

void plot_result(const PlotArgs& a) {
  if (a.render || a.axis || a.position || a.colour)
    throw std::invalid_argument(a.file + ": --axis, --position, --colour and --render are for snapshots (.h5), not results (.json)");
  run_script("result_plot.py", {a.file, "-o", output_of(a, false)});
}

void run_plot(const PlotArgs& a) {
  const std::string ext = lower_extension(a.file);
  if (ext == ".h5")
    plot_snapshot(a);
  else if (ext == ".json")
    plot_result(a);
  else
    throw std::invalid_argument(a.file + ": unknown extension '" + ext + "': give a snapshot (.h5) or a result (.json)");
}

}  // namespace

void add_plot_command(CLI::App& app) {
  using checks::Bound;
  auto args = std::make_shared<PlotArgs>();
  CLI::App* cmd = app.add_subcommand("plot", "a picture of a snapshot (.h5: a cut through the box, or --render) or of a result (.json)");
  cmd->add_option("file", args->file, "snapshot FILE.h5 (pack --snapshot, estimate --snapshots) or result FILE.json")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("-o,--output", args->output, "picture to write, .png or .svg (default: FILE with .png)")->check(checks::output_file());
  cmd->add_option("--axis", args->axis, "snapshot: the cut is normal to this axis (default z)")->check(CLI::IsMember({"x", "y", "z"}));
  cmd->add_option("--position", args->position, "snapshot: the cut's place along the axis, a share of the box edge (default 0.5)")
      ->check(checks::real(0.0, Bound::closed, 1.0, Bound::open));
  cmd->add_option("--colour,--color", args->colour, "snapshot: colour the spheres by fraction (default) or active (active/boundary)")
      ->check(CLI::IsMember({"fraction", "active"}));
  cmd->add_flag("--render", args->render, "snapshot: a 3D view (ParaView glyphs, pvbatch) saved as PNG instead of the cut");
  cmd->callback([args] { run_plot(*args); });
}

}  // namespace resos::app
