// The split of ptzcald from its heavy libraries: the executable links neither OpenCV nor Ceres
// (read from its ELF dynamic section, by a reader checked on the vision module, which must link
// them), an idle daemon maps neither, and a daemon that cannot find its vision module fails a
// recalibration with an error naming the module, and stays up.
#include <elf.h>
#include <gtest/gtest.h>
#include <stdlib.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include "tests/integration/daemon/daemon_fixture.h"

namespace ptzcal::testing {
namespace {

// The DT_NEEDED entries of a 64-bit ELF file, from its SHT_DYNAMIC section and the string table
// that section links to; nullopt when the file is not such an ELF.
std::optional<std::vector<std::string>> NeededLibraries(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::vector<char> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (bytes.size() < sizeof(Elf64_Ehdr) || std::memcmp(bytes.data(), ELFMAG, SELFMAG) != 0 ||
      bytes[EI_CLASS] != ELFCLASS64)
    return std::nullopt;
  Elf64_Ehdr eh;
  std::memcpy(&eh, bytes.data(), sizeof eh);
  auto section = [&](size_t i) -> std::optional<Elf64_Shdr> {
    const size_t at = eh.e_shoff + i * eh.e_shentsize;
    if (i >= eh.e_shnum || at + sizeof(Elf64_Shdr) > bytes.size()) return std::nullopt;
    Elf64_Shdr sh;
    std::memcpy(&sh, bytes.data() + at, sizeof sh);
    return sh;
  };
  for (size_t i = 0; i < eh.e_shnum; ++i) {
    auto dyn = section(i);
    if (!dyn || dyn->sh_type != SHT_DYNAMIC) continue;
    auto strtab = section(dyn->sh_link);
    if (!strtab || dyn->sh_offset + dyn->sh_size > bytes.size() || strtab->sh_offset + strtab->sh_size > bytes.size())
      return std::nullopt;
    std::vector<std::string> needed;
    for (size_t off = 0; off + sizeof(Elf64_Dyn) <= dyn->sh_size; off += sizeof(Elf64_Dyn)) {
      Elf64_Dyn d;
      std::memcpy(&d, bytes.data() + dyn->sh_offset + off, sizeof d);
      if (d.d_tag == DT_NULL) break;
      if (d.d_tag == DT_NEEDED && d.d_un.d_val < strtab->sh_size)
        needed.emplace_back(bytes.data() + strtab->sh_offset + d.d_un.d_val);
    }
    return needed;
  }
  return std::vector<std::string>{};
}

bool Heavy(const std::string& lib) {
  for (const char* prefix : {"libopencv", "libceres", "libglog", "libgdal", "libprotobuf", "libspqr", "libcholmod",
                             "liblapack", "libtbb"})
    if (lib.rfind(prefix, 0) == 0) return true;
  return false;
}

TEST(DaemonSplitTest, PtzcaldNeedsNeitherOpenCvNorCeres) {
  auto needed = NeededLibraries(PtzcaldPath());
  ASSERT_TRUE(needed) << PtzcaldPath() << " is not a 64-bit ELF file";
  ASSERT_FALSE(needed->empty());
  EXPECT_NE(std::find(needed->begin(), needed->end(), "libc.so.6"), needed->end());
  for (const std::string& lib : *needed) EXPECT_FALSE(Heavy(lib)) << "ptzcald links " << lib;
}

TEST(DaemonSplitTest, TheVisionModuleIsWhereOpenCvIs) {
  const std::string module = std::string(PTZCAL_BINARY_DIR) + "/modules/ptzcal_vision.so";
  auto needed = NeededLibraries(module);
  ASSERT_TRUE(needed) << module << " is not a 64-bit ELF file";
  EXPECT_NE(std::find(needed->begin(), needed->end(), "libopencv_core.so.406"), needed->end());
  EXPECT_NE(std::find(needed->begin(), needed->end(), "libopencv_features2d.so.406"), needed->end());
}

int MappedMatching(pid_t pid, const std::string& part) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/maps");
  std::string line;
  int n = 0;
  while (std::getline(f, line))
    if (line.find(part) != std::string::npos) ++n;
  return n;
}

TEST(DaemonSplitTest, AnIdleDaemonMapsNoOpenCv) {
  const std::string dir = MakeTempDir("ptzcald-split-");
  DaemonProcess d(dir);
  ASSERT_TRUE(d.Start()) << d.log();
  JsonClient c;
  ASSERT_TRUE(c.Connect(d.socket_path()));
  auto r = c.Call({{"command", "status"}});
  ASSERT_TRUE(r && (*r)["class"] == "REPLY");
  EXPECT_EQ(MappedMatching(d.pid(), "libopencv"), 0);
  EXPECT_EQ(MappedMatching(d.pid(), "ptzcal_vision.so"), 0);
  EXPECT_EQ(MappedMatching(d.pid(), "ptzcal_mock_camera.so"), 0);
  EXPECT_TRUE(d.Stop());
}

TEST(DaemonSplitTest, AMissingVisionModuleFailsTheJobAndNotTheDaemon) {
  const std::string dir = MakeTempDir("ptzcald-split-");
  const std::string empty = dir + "/no-modules";
  std::filesystem::create_directories(empty);
  ASSERT_EQ(setenv("PTZCAL_MODULE_DIR", empty.c_str(), 1), 0);  // inherited by the daemon
  DaemonProcess d(dir);
  const bool started = d.Start();
  unsetenv("PTZCAL_MODULE_DIR");
  ASSERT_TRUE(started) << d.log();
  JsonClient c;
  ASSERT_TRUE(c.Connect(d.socket_path()));
  auto r = c.Call({{"command", "recalibrate"}, {"zooms", {0.0}}});
  ASSERT_TRUE(r && (*r)["class"] == "REPLY") << (r ? r->dump() : "no reply");
  std::optional<nlohmann::json> done;
  while (auto e = c.Next(60000)) {
    if ((*e)["class"] == "JOB" && (*e)["state"] != "running") {
      done = *e;
      break;
    }
  }
  ASSERT_TRUE(done) << "no JOB event";
  EXPECT_EQ((*done)["state"], "failed") << done->dump();
  EXPECT_EQ((*done)["code"], "internal") << done->dump();
  const std::string error = done->value("error", "");
  EXPECT_NE(error.find("vision module"), std::string::npos) << error;
  EXPECT_NE(error.find(empty + "/ptzcal_vision.so"), std::string::npos) << error;
  auto status = c.Call({{"command", "status"}});
  ASSERT_TRUE(status && (*status)["class"] == "REPLY") << "the daemon did not survive";
  EXPECT_TRUE(d.Stop());
}

}  // namespace
}  // namespace ptzcal::testing
