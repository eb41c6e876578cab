// Writes the DRIVER OPTIONS section of ptzcald.toml(5) in scdoc syntax from the driver table
// (drivers/registry/registry.h), so that the manual page documents exactly the options, types,
// ranges and defaults the daemon validates. Run at build time by docs/man/CMakeLists.txt.
#include <cstdio>
#include <string>

#include "drivers/registry/registry.h"

namespace {

namespace drivers = ptzcal::drivers;

// scdoc treats * and _ as emphasis and \ as an escape; option keys and defaults contain them.
std::string Escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '*' || c == '_' || c == '\\') out += '\\';
    out += c;
  }
  return out;
}

void Options(const std::vector<drivers::OptionSpec>& options) {
  for (const auto& o : options) {
    // Built with append(): GCC 12 warns falsely (-Wrestrict, PR 105329) on "*" + std::string.
    std::string line;
    line.append("*").append(Escape(o.key)).append("* = ").append(Escape(drivers::DescribeValue(o)));
    const std::string def = drivers::FormatDefault(o);
    if (!def.empty()) line.append(" (default ").append(Escape(def)).append(")");
    else if (o.required) line.append(" (required)");
    // A line that starts with "-" would begin a list.
    std::string doc = Escape(o.doc);
    if (!doc.empty() && (doc[0] == '-' || doc[0] == '.')) {
      std::string escaped(1, '\\');
      escaped.append(doc);
      doc = std::move(escaped);
    }
    std::printf("%s\n\t%s\n\n", line.c_str(), doc.c_str());
  }
}

}  // namespace

int main() {
  std::printf("The keys of *[ptz]* besides *driver*, per driver, and of *[frames]* besides *source*, per\n"
              "source. Options of the command line of *ptzcal ptz* are the same keys, spelled\n"
              "*--key-with-dashes*.\n\n");
  for (const auto* spec : drivers::PtzDriverTable()) {
    std::printf("## [ptz] driver = \"%s\"\n\n%s.\n\n", Escape(spec->name).c_str(), Escape(spec->summary).c_str());
    Options(drivers::PtzDriverOptions(*spec));
  }
  for (const auto* spec : drivers::FrameSourceTable()) {
    std::printf("## [frames] source = \"%s\"\n\n%s.\n\n", Escape(spec->name).c_str(), Escape(spec->summary).c_str());
    Options(spec->options);
  }
  return 0;
}
