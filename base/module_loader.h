// Loading a shared object at run time, with errors a person can act on: the heavy optional
// libraries (OpenCV and Ceres behind ptzcald's vision module, a network or streaming library
// behind a driver that is only sometimes configured) are loaded with dlopen(3) on first use, so
// that a daemon which never needs them neither maps nor relocates them at start-up.
//
// Two uses:
// - a ptzcal module (a CMake MODULE library of our own, installed under
//   <libdir>/ptzcal/, see docs/packaging.md): FindModule(file_name, ModuleSearchDirs(env)) gives
//   the path, LoadedModule::Open loads it, Symbol<T>() resolves its entry point;
// - a system library by soname ("libcurl.so.4"): LoadedModule::Open with the soname lets the
//   dynamic loader search its usual paths.
//
// Every failure is a std::expected error string naming what was tried (the path, the symbol,
// dlerror()'s text); nothing here throws or aborts. A module is opened RTLD_NOW | RTLD_LOCAL: an
// unresolved symbol fails at Open rather than at a later call, and the module's dependencies do
// not leak into the global namespace. LoadedModule is move-only and dlclose()s when destroyed,
// unless Leak() says the module must stay for the life of the process (a module with static
// destructors or threads of its own, such as OpenCV's).
#pragma once

#include <expected>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace ptzcal {

class LoadedModule {
 public:
  // Opens PATH (a path with a '/', or a soname searched by the dynamic loader).
  static std::expected<LoadedModule, std::string> Open(const std::string& path);

  LoadedModule() = default;
  LoadedModule(LoadedModule&& other) noexcept
      : handle_(std::exchange(other.handle_, nullptr)), path_(std::move(other.path_)) {}
  LoadedModule& operator=(LoadedModule&& other) noexcept;
  LoadedModule(const LoadedModule&) = delete;
  LoadedModule& operator=(const LoadedModule&) = delete;
  ~LoadedModule();

  bool is_open() const { return handle_ != nullptr; }
  const std::string& path() const { return path_; }

  // The address of symbol NAME, or an error naming the symbol and the module.
  std::expected<void*, std::string> Address(const char* name) const;

  // The symbol NAME as a T* (a function pointer type for an entry point:
  // Symbol<MakeVision()>("ptzcal_make_vision") gives a MakeVision*).
  template <typename T>
  std::expected<T*, std::string> Symbol(const char* name) const {
    auto address = Address(name);
    if (!address) return std::unexpected(address.error());
    return reinterpret_cast<T*>(*address);
  }

  // Keeps the module mapped for the rest of the process (no dlclose in the destructor).
  void Leak() { handle_ = nullptr; }

 private:
  LoadedModule(void* handle, std::string path) : handle_(handle), path_(std::move(path)) {}
  void* handle_ = nullptr;
  std::string path_;
};

// Where ptzcal's modules are looked for, in order:
// 1. the directory in environment variable ENV_VAR when it is set and not empty (tests, a
//    relocated install), and only that directory: an override is not silently bypassed;
// 2. the install directory relative to the running executable (<exe>/../<libdir>/ptzcal for the
//    layout it was configured with), so a relocated or DESTDIR-staged install finds its own;
// 3. the configured install directory (<prefix>/<libdir>/ptzcal);
// 4. the build tree's module directory (tests and benchmarks run from the build tree).
std::vector<std::string> ModuleSearchDirs(std::string_view env_var);

// The first DIRS/FILE_NAME that exists, or an error listing every path tried.
std::expected<std::string, std::string> FindModule(std::string_view file_name,
                                                   const std::vector<std::string>& dirs);

}  // namespace ptzcal
