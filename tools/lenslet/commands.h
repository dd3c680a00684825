#pragma once
// The subcommands of the offline tool. Each registers its options on the
// CLI11 app and returns the process exit status when run.

#include <functional>

#include <CLI/CLI.hpp>

namespace lenslet::tool {

// Exit statuses shared by all subcommands.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;  // bad input file, failed write
inline constexpr int kExitUsage = 2;    // bad option value

using Runner = std::function<int()>;

Runner addRenderCommand(CLI::App& app);
Runner addCiirCommand(CLI::App& app);
Runner addPsnrCommand(CLI::App& app);
Runner addBenchCommand(CLI::App& app);
Runner addEvalCommand(CLI::App& app);
Runner addRecordCommand(CLI::App& app);
Runner addProbeCommand(CLI::App& app);

}  // namespace lenslet::tool
