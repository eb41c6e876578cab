#include "calib/io/atomic_file.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

namespace ptzcal::calib::io {
namespace {

namespace fs = std::filesystem;

class AtomicFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string tmpl = (fs::temp_directory_path() / "ptzcal_atomic_XXXXXX").string();
    ASSERT_NE(::mkdtemp(tmpl.data()), nullptr);
    dir_ = tmpl;
  }
  void TearDown() override { fs::remove_all(dir_); }
  size_t NumEntries() const {
    return static_cast<size_t>(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()));
  }
  fs::path dir_;
};

TEST_F(AtomicFileTest, WritesReplacesAndLeavesNoTemporary) {
  const std::string path = (dir_ / "out.json").string();
  ASSERT_TRUE(WriteFileAtomic(path, "first").has_value());
  EXPECT_EQ(ReadFile(path).value(), "first");
  ASSERT_TRUE(WriteFileAtomic(path, std::string(100000, 'x')).has_value());
  EXPECT_EQ(ReadFile(path).value(), std::string(100000, 'x'));
  EXPECT_EQ(NumEntries(), 1u);  // the temporary was renamed, not left beside
}

TEST_F(AtomicFileTest, MissingDirectoryIsAnIoErrorAndTargetUntouched) {
  const std::string path = (dir_ / "no" / "such" / "out.json").string();
  auto r = WriteFileAtomic(path, "x");
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, Errc::kIo);
  EXPECT_NE(r.error().message.find(path), std::string::npos);
}

TEST_F(AtomicFileTest, RenameOntoADirectoryFailsAndCleansUp) {
  fs::create_directory(dir_ / "taken");
  auto r = WriteFileAtomic((dir_ / "taken").string(), "x");
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, Errc::kIo);
  EXPECT_EQ(NumEntries(), 1u);  // only "taken": the temporary was removed
}

TEST_F(AtomicFileTest, ReadingADirectoryIsAnError) {
  auto r = ReadFile(dir_.string());
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, Errc::kIo);
}

}  // namespace
}  // namespace ptzcal::calib::io
