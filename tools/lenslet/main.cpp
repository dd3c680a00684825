// lenslet: the offline tool of the Lenslet unit (render, reconstruct,
// compare, benchmark, record and probe cameras) on the same pipeline the
// service runs.

#include <exception>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/core.h>

#include "tools/lenslet/commands.h"

int main(int argc, char** argv) {
  CLI::App app{"lenslet: integral-imaging EIAs from RGB-D frames, and their evaluation"};
  app.require_subcommand(1);
  using namespace lenslet::tool;
  std::vector<std::pair<CLI::App*, Runner>> commands;
  for (auto add : {addRenderCommand, addCiirCommand, addPsnrCommand, addBenchCommand,
                   addEvalCommand, addRecordCommand, addProbeCommand}) {
    Runner run = add(app);
    commands.emplace_back(app.get_subcommands({}).back(), std::move(run));
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int status = app.exit(e);
    return status == 0 ? 0 : kExitUsage;
  }
  try {
    for (auto& [sub, run] : commands) {
      if (sub->parsed()) {
        return run();
      }
    }
  } catch (const std::exception& e) {
    // Reaching here is a bug: commands report expected failures themselves.
    fmt::print(stderr, "lenslet: internal error: {}\n", e.what());
    return kExitFailure;
  }
  return kExitUsage;
}
