#include "tools/ptzcal/ptz_driver_makers.h"

#include <map>
#include <utility>

namespace ptzcal::tools {
namespace {

// A function-local static, so registration from other translation units' static objects works
// whatever the initialisation order.
std::map<std::string, PtzDriverMaker, std::less<>>& MakerRegistry() {
  static std::map<std::string, PtzDriverMaker, std::less<>> registry;
  return registry;
}

}  // namespace

RegisterPtzDriverMaker::RegisterPtzDriverMaker(PtzDriverMaker maker) {
  std::string name = maker.name;
  MakerRegistry()[name] = std::move(maker);
}

const PtzDriverMaker* FindPtzDriverMaker(std::string_view name) {
  auto& registry = MakerRegistry();
  auto it = registry.find(name);
  return it == registry.end() ? nullptr : &it->second;
}

std::vector<const PtzDriverMaker*> PtzDriverMakers() {
  std::vector<const PtzDriverMaker*> out;
  for (const auto& [name, maker] : MakerRegistry()) out.push_back(&maker);
  return out;
}

}  // namespace ptzcal::tools
