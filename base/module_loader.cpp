#include "base/module_loader.h"

#include <dlfcn.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <system_error>

#ifndef PTZCAL_MODULE_DIR_FROM_BINDIR
#define PTZCAL_MODULE_DIR_FROM_BINDIR ""
#endif
#ifndef PTZCAL_MODULE_INSTALL_DIR
#define PTZCAL_MODULE_INSTALL_DIR ""
#endif
#ifndef PTZCAL_MODULE_BUILD_DIR
#define PTZCAL_MODULE_BUILD_DIR ""
#endif

namespace ptzcal {

namespace {

std::string LastDlError() {
  const char* text = dlerror();
  return text != nullptr ? text : "unknown dynamic loader error";
}

}  // namespace

std::expected<LoadedModule, std::string> LoadedModule::Open(const std::string& path) {
  dlerror();
  void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (handle == nullptr) return std::unexpected("cannot load " + path + ": " + LastDlError());
  return LoadedModule(handle, path);
}

LoadedModule& LoadedModule::operator=(LoadedModule&& other) noexcept {
  if (this != &other) {
    if (handle_ != nullptr) dlclose(handle_);
    handle_ = std::exchange(other.handle_, nullptr);
    path_ = std::move(other.path_);
  }
  return *this;
}

LoadedModule::~LoadedModule() {
  if (handle_ != nullptr) dlclose(handle_);
}

std::expected<void*, std::string> LoadedModule::Address(const char* name) const {
  if (handle_ == nullptr) {
    return std::unexpected(std::string("cannot resolve ") + name + ": no module is open");
  }
  dlerror();
  void* address = dlsym(handle_, name);
  if (address == nullptr) {
    return std::unexpected(std::string("cannot resolve ") + name + " in " + path_ + ": " +
                           LastDlError());
  }
  return address;
}

std::vector<std::string> ModuleSearchDirs(std::string_view env_var) {
  std::vector<std::string> dirs;
  if (!env_var.empty()) {
    const char* value = std::getenv(std::string(env_var).c_str());
    if (value != nullptr && *value != '\0') return {value};
  }
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec && std::string_view(PTZCAL_MODULE_DIR_FROM_BINDIR).size() > 0) {
    dirs.push_back((exe.parent_path() / PTZCAL_MODULE_DIR_FROM_BINDIR).lexically_normal().string());
  }
  for (const char* dir : {PTZCAL_MODULE_INSTALL_DIR, PTZCAL_MODULE_BUILD_DIR}) {
    if (*dir != '\0' && (dirs.empty() || dirs.front() != dir)) dirs.emplace_back(dir);
  }
  return dirs;
}

std::expected<std::string, std::string> FindModule(std::string_view file_name,
                                                   const std::vector<std::string>& dirs) {
  std::string tried;
  for (const std::string& dir : dirs) {
    const std::string path = (std::filesystem::path(dir) / file_name).string();
    if (access(path.c_str(), R_OK) == 0) return path;
    tried += (tried.empty() ? "" : ", ") + path;
  }
  if (tried.empty()) tried = "no directory to search";
  return std::unexpected("module " + std::string(file_name) + " not found (tried " + tried + ")");
}

}  // namespace ptzcal
