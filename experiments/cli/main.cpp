// The `proprio` command: one function pair per subcommand (add...: options, run...: action).

#include <CLI/CLI.hpp>
#include <csignal>
#include <exception>
#include <iostream>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "proprio/core/urdf_loader.h"
#include "proprio/experiments/inspect.h"
#include "proprio/experiments/runner.h"
#include "proprio/experiments/sweep.h"

namespace {

struct InspectArgs {
  std::string urdf;
  std::vector<std::string> packages;  // NAME=DIR
  bool fixed_base = false;
  bool json = false;
};

CLI::App* addInspect(CLI::App& app, InspectArgs* args) {
  CLI::App* cmd = app.add_subcommand("inspect", "Load a URDF and report what the model holds");
  cmd->add_option("urdf", args->urdf, "URDF file")->required();
  cmd->add_option("--package", args->packages,
                  "Resolve package://NAME/... to DIR/... (NAME=DIR, repeatable; otherwise "
                  "ROS_PACKAGE_PATH is searched)")
      ->expected(1)
      ->take_all();
  cmd->add_flag("--fixed-base", args->fixed_base, "Weld the root link to the world");
  cmd->add_flag("--json", args->json, "Print one JSON object instead of text");
  return cmd;
}

std::map<std::string, std::string> parsePackages(const std::vector<std::string>& items) {
  std::map<std::string, std::string> packages;
  for (const auto& item : items) {
    const size_t eq = item.find('=');
    if (eq == 0 || eq == std::string::npos || eq + 1 == item.size())
      throw std::invalid_argument("--package expects NAME=DIR, got '" + item + "'");
    packages[item.substr(0, eq)] = item.substr(eq + 1);
  }
  return packages;
}

int runInspect(const InspectArgs& args) {
  proprio::LoadOptions options;
  options.floating_base = !args.fixed_base;
  options.packages = parsePackages(args.packages);
  const proprio::RobotModel model = proprio::loadUrdf(args.urdf, options);
  std::cout << (args.json ? proprio::inspectJsonString(model) : proprio::inspectText(model));
  return 0;
}

struct RunArgs {
  std::string scenario;
  proprio::RunOptions options;
  bool no_progress = false;
  bool no_plots = false;
  bool no_view = false;
};

CLI::App* addRun(CLI::App& app, RunArgs* args) {
  CLI::App* cmd =
      app.add_subcommand("run", "Simulate a scenario, estimate the contacts and evaluate them");
  cmd->add_option("scenario", args->scenario, "Scenario file (YAML, see docs/scenario.md)")
      ->required();
  cmd->add_option("--out", args->options.out_dir, "Output folder (created when missing)")
      ->required();
  cmd->add_flag("--no-progress", args->no_progress, "No progress line on stderr");
  cmd->add_flag("--no-plots", args->no_plots, "Do not write the SVG figures");
  cmd->add_flag("--no-view", args->no_view, "Do not write view.html (the run in 3-D)");
  cmd->add_flag("--strict", args->options.strict,
                "The first sensor stream fault (NaN, gap, bad time stamp, saturation) is an error "
                "naming the log line and column");
  return cmd;
}

int runRun(RunArgs args) {
  args.options.progress = !args.no_progress;
  args.options.plots = !args.no_plots;
  args.options.view = !args.no_view;
  proprio::runScenarioFile(args.scenario, args.options);
  return 0;
}

struct ReplayArgs {
  proprio::ReplayOptions replay;
  std::vector<std::string> packages;  // NAME=DIR
  proprio::RunOptions options;
  bool no_progress = false;
  bool no_plots = false;
  bool no_view = false;
};

CLI::App* addReplay(CLI::App& app, ReplayArgs* args) {
  CLI::App* cmd = app.add_subcommand("replay", "Estimate the contacts from a recorded sensor log");
  cmd->add_option("log", args->replay.log, "Sensor log (CSV, see docs/sensor_log.md)")->required();
  cmd->add_option("--robot", args->replay.urdf, "URDF of the robot")->required();
  cmd->add_option("--package", args->packages,
                  "Resolve package://NAME/... to DIR/... (NAME=DIR, repeatable)")
      ->expected(1)
      ->take_all();
  cmd->add_option("--out", args->options.out_dir, "Output folder (created when missing)")
      ->required();
  cmd->add_option("--scenario", args->replay.scenario,
                  "Scenario file whose observer and observer_variants sections configure the "
                  "observer");
  cmd->add_option("--rate", args->replay.rate, "Sample rate in Hz (default: from the log)");
  cmd->add_flag("--no-progress", args->no_progress, "No progress line on stderr");
  cmd->add_flag("--no-plots", args->no_plots, "Do not write the SVG figures");
  cmd->add_flag("--no-view", args->no_view, "Do not write view.html (the run in 3-D)");
  cmd->add_flag("--strict", args->options.strict,
                "The first sensor stream fault (NaN, gap, bad time stamp, saturation, a cut last "
                "line) is an error naming the log line and column");
  return cmd;
}

int runReplay(ReplayArgs args) {
  args.replay.packages = parsePackages(args.packages);
  args.options.progress = !args.no_progress;
  args.options.plots = !args.no_plots;
  args.options.view = !args.no_view;
  proprio::replayLog(args.replay, args.options);
  return 0;
}

volatile bool g_stop = false;
extern "C" void onInterrupt(int) { g_stop = true; }

struct SweepArgs {
  std::string sweep, shard;
  proprio::SweepOptions options;
  bool no_progress = false;
  bool no_plots = false;
};

CLI::App* addSweep(CLI::App& app, SweepArgs* args) {
  CLI::App* cmd = app.add_subcommand(
      "sweep", "Run a benchmark campaign of random contacts (see docs/sweep.md)");
  cmd->add_option("sweep", args->sweep, "Sweep file (YAML)")->required();
  cmd->add_option("--out", args->options.out_dir, "Output folder (created when missing)")
      ->required();
  cmd->add_option("--jobs", args->options.jobs, "Worker threads (default 1)");
  cmd->add_option("--shard", args->shard, "Run shard K of N (K/N, 0 <= K < N)");
  cmd->add_flag("--no-progress", args->no_progress, "No progress bar on stderr");
  cmd->add_flag("--no-plots", args->no_plots, "Do not write the SVG figures");
  return cmd;
}

int runSweep(SweepArgs args) {
  if (!args.shard.empty()) args.options.shard = proprio::parseShard(args.shard);
  args.options.progress = !args.no_progress;
  args.options.plots = !args.no_plots;
  args.options.stop = &g_stop;
  std::signal(SIGINT, onInterrupt);
  std::signal(SIGTERM, onInterrupt);
  const proprio::SweepResult r = proprio::runSweepFile(args.sweep, args.options);
  return r.complete ? 0 : 130;
}

struct MergeArgs {
  std::vector<std::string> dirs;
  std::string out;
  bool no_plots = false;
};

CLI::App* addMerge(CLI::App& app, MergeArgs* args) {
  CLI::App* cmd = app.add_subcommand("sweep-merge", "Merge the shard folders of a sweep");
  cmd->add_option("dirs", args->dirs, "Shard output folders")->required();
  cmd->add_option("--out", args->out, "Output folder (created when missing)")->required();
  cmd->add_flag("--no-plots", args->no_plots, "Do not write the SVG figures");
  return cmd;
}

int runMerge(const MergeArgs& args) {
  const proprio::SweepResult r = proprio::mergeSweeps(args.dirs, args.out, !args.no_plots);
  return r.complete ? 0 : 3;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"proprio: contact estimation on humanoids from proprioception", "proprio"};
  app.require_subcommand(1);
  InspectArgs inspect_args;
  CLI::App* inspect = addInspect(app, &inspect_args);
  RunArgs run_args;
  CLI::App* run = addRun(app, &run_args);
  ReplayArgs replay_args;
  CLI::App* replay = addReplay(app, &replay_args);
  SweepArgs sweep_args;
  CLI::App* sweep = addSweep(app, &sweep_args);
  MergeArgs merge_args;
  CLI::App* merge = addMerge(app, &merge_args);
  CLI11_PARSE(app, argc, argv);
  try {
    if (inspect->parsed()) return runInspect(inspect_args);
    if (run->parsed()) return runRun(run_args);
    if (replay->parsed()) return runReplay(replay_args);
    if (sweep->parsed()) return runSweep(sweep_args);
    if (merge->parsed()) return runMerge(merge_args);
  } catch (const std::exception& e) {
    std::cerr << "proprio " << app.get_subcommands().front()->get_name() << ": error: " << e.what()
              << "\n";
    return 1;
  }
  return 0;
}
