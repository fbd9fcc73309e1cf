// Registry of rins-emu subcommands. Each subcommand lives in its own cmd_<name>.cpp in this folder
// (picked up by CMake automatically) and registers itself with a static RegisterCommand object:
//
//   static rins::emu::cli::RegisterCommand reg("generate", "Synthesize a recording", &setup);
//   // setup(CLI::App& sub) adds options and sets sub.callback(...)
//
// Error contract (docs/interfaces.md section 1): throw InputError for bad usage or bad input
// (exit status 2, one line naming the file/line/field), any other std::exception is a failure (1).
// DamagedInput: the command completed and wrote its outputs, but its input was damaged (exit status
// 3, one warning line with the counts).
#pragma once

#include <CLI/CLI.hpp>

#include <stdexcept>
#include <string>
#include <vector>

#include "emu/scenario.h"

namespace rins::emu::cli {

struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct DamagedInput : std::runtime_error {
  using std::runtime_error::runtime_error;
};

using SetupFn = void (*)(CLI::App& sub);

struct CommandEntry {
  const char* name;
  const char* help;
  SetupFn setup;
};

std::vector<CommandEntry>& command_registry();

// --passes N|auto (calibrate, run, montecarlo): boots of the board with the flash kept. auto (the
// default, the recommended procedure) = 2 when the first boot self-calibrates from nominal parameters,
// else 1. Returns HarnessOptions::passes (0 = auto).
inline constexpr const char* kPassesHelp =
    "boots of the board, the flash kept: boot k+1 self-calibrates from the set boot k stored (1..5 | auto; "
    "auto = 2 from nominal parameters, 1 from a stored calibrated set) [auto]";
inline int parse_passes(const std::string& v) {
  if (v == "auto") return 0;
  std::size_t end = 0;
  int n = -1;
  try {
    n = std::stoi(v, &end);
  } catch (const std::exception&) {
    end = 0;
  }
  if (end != v.size() || n < 1 || n > 5) throw InputError("--passes: '" + v + "' is not 1..5 or auto");
  return n;
}

// The scenario of --scenario (a bad file is an InputError) with --model applied when not empty.
inline emu::Scenario load_scenario_arg(const std::string& file, const std::string& model) {
  emu::Scenario s;
  try {
    s = emu::load_scenario(file);
  } catch (const emu::ScenarioError& e) {
    throw InputError(e.what());
  }
  if (!model.empty()) {
    if (model != "paper" && model != "traditional" && model != "paper-size")
      throw InputError("--model: '" + model + "' is not paper, traditional or paper-size");
    s.filter.model = model;
  }
  return s;
}

struct RegisterCommand {
  RegisterCommand(const char* name, const char* help, SetupFn setup) {
    command_registry().push_back({name, help, setup});
  }
};

}  // namespace rins::emu::cli
