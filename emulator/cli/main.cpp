// rins-emu: the emulated board and its tools. Subcommands register themselves (commands.h).
#include <algorithm>
#include <csignal>
#include <cstdio>
#include <exception>
#include <string>

#include "commands.h"

namespace rins::emu::cli {
std::vector<CommandEntry>& command_registry() {
  static std::vector<CommandEntry> registry;
  return registry;
}
}  // namespace rins::emu::cli

int main(int argc, char** argv) {
  using namespace rins::emu::cli;
  // A file-size limit makes writes fail (EFBIG) instead of killing the process: the failure is
  // reported (exit 1, the file named) and no partial output is left.
  std::signal(SIGXFSZ, SIG_IGN);
  CLI::App app{"rins-emu: emulated rotational INS board (emulator, firmware on the emulated HAL)"};
  app.set_version_flag("--version", std::string("rins-emu ") + RINS_VERSION);
  app.require_subcommand(1);
  auto& reg = command_registry();
  std::sort(reg.begin(), reg.end(),
            [](const CommandEntry& a, const CommandEntry& b) { return std::string(a.name) < b.name; });
  for (const auto& c : reg) c.setup(*app.add_subcommand(c.name, c.help));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  } catch (const DamagedInput& e) {
    std::fprintf(stderr, "rins-emu: warning: %s\n", e.what());
    return 3;
  } catch (const InputError& e) {
    std::fprintf(stderr, "rins-emu: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rins-emu: failure: %s\n", e.what());
    return 1;
  }
  return 0;
}
