// ptzcal: the command-line tool for offline calibration and hardware bring-up.
#include <cstdio>
#include <string>
#include <vector>

#include "ptzcal_version.h"
#include "tools/ptzcal/command.h"

namespace {

void PrintHelp() {
  std::printf("usage: ptzcal COMMAND [OPTIONS...]\n"
              "       ptzcal selfcal IMAGE... [--angles FILE] [options]   calibrate from images\n"
              "       ptzcal selfcal --matches FILE [options]             calibrate from matches\n"
              "       ptzcal --version\n\ncommands:\n");
  for (const auto& [name, cmd] : ptzcal::tools::CommandRegistry())
    std::printf("  %-10s %s\n", name.c_str(), cmd.summary.c_str());
  std::printf("\n`ptzcal COMMAND --help` describes a command; ptzcal(1) and docs/cli.md have them all.\n");
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty() || args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
    PrintHelp();
    return args.empty() ? ptzcal::tools::kExitUsage : ptzcal::tools::kExitOk;
  }
  if (args[0] == "--version") {
    std::printf("ptzcal %s\n", PTZCAL_VERSION_STRING);
    return ptzcal::tools::kExitOk;
  }
  auto& registry = ptzcal::tools::CommandRegistry();
  auto it = registry.find(args[0]);
  if (it == registry.end()) {
    std::fprintf(stderr, "ptzcal: unknown command '%s' (see ptzcal --help)\n", args[0].c_str());
    return ptzcal::tools::kExitUsage;
  }
  return it->second.run(std::span<const std::string>(args).subspan(1));
}
