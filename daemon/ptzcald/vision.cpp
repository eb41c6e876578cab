#include "daemon/ptzcald/vision.h"

#include <mutex>

#include "base/module_loader.h"
#include "daemon/core/log.h"
#include "daemon/ptzcald/recalibration_job.h"

namespace ptzcal::daemon {
namespace {

PTZCAL_LOG_CATEGORY(kLog, "Vision");

std::expected<VisionModule*, std::string> LoadVision() {
  auto path = FindModule(kVisionModule, ModuleSearchDirs("PTZCAL_MODULE_DIR"));
  if (!path) return std::unexpected("vision module: " + path.error());
  auto module = LoadedModule::Open(*path);
  if (!module) return std::unexpected("vision module: " + module.error());
  auto entry = module->Symbol<VisionEntryFn>(kVisionEntry);
  if (!entry) return std::unexpected("vision module: " + entry.error());
  VisionModule* vision = (*entry)();
  if (vision == nullptr) return std::unexpected("vision module: " + *path + " made no module object");
  // OpenCV and Ceres keep threads and static state: the module stays for the life of the process.
  module->Leak();
  PTZCAL_LOG(kLog, kInfo) << "loaded " << *path;
  return vision;
}

}  // namespace

std::expected<VisionModule*, std::string> Vision() {
  static std::once_flag once;
  static std::expected<VisionModule*, std::string> loaded = std::unexpected(std::string("not loaded"));
  std::call_once(once, [] {
    loaded = LoadVision();
    if (!loaded) PTZCAL_LOG(kLog, kError) << loaded.error();
  });
  return loaded;
}

SolveFn MakeModuleSolver() {
  return [](const ZoomSolveInput& input, const RecalibrationSection& plan, const std::atomic<bool>& cancel,
            const SolveProgress& progress) -> Result<ZoomCalibration> {
    auto vision = Vision();
    if (!vision) return MakeError(Errc::kInternal, vision.error());
    return (*vision)->Solve(input, plan, cancel, progress);
  };
}

}  // namespace ptzcal::daemon
