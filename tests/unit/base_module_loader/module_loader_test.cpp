#include "base/module_loader.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <stdlib.h>

#include <string>

namespace ptzcal {
namespace {

using ::testing::HasSubstr;

const std::string kDir = PTZCAL_TEST_MODULE_DIR;

TEST(ModuleLoaderTest, FindsOpensAndCallsAModule) {
  auto path = FindModule("ptzcal_test_module_good.so", {"/nonexistent/ptzcal", kDir});
  ASSERT_TRUE(path.has_value()) << path.error();
  EXPECT_EQ(*path, kDir + "/ptzcal_test_module_good.so");
  auto module = LoadedModule::Open(*path);
  ASSERT_TRUE(module.has_value()) << module.error();
  EXPECT_TRUE(module->is_open());
  auto answer = module->Symbol<int(int)>("ptzcal_test_answer");
  ASSERT_TRUE(answer.has_value()) << answer.error();
  EXPECT_EQ((*answer)(7), 42);
}

TEST(ModuleLoaderTest, AMissingSymbolNamesTheSymbolAndTheModule) {
  auto module = LoadedModule::Open(kDir + "/ptzcal_test_module_good.so");
  ASSERT_TRUE(module.has_value()) << module.error();
  auto missing = module->Symbol<int(int)>("ptzcal_no_such_entry");
  ASSERT_FALSE(missing.has_value());
  EXPECT_THAT(missing.error(), HasSubstr("ptzcal_no_such_entry"));
  EXPECT_THAT(missing.error(), HasSubstr("ptzcal_test_module_good.so"));
}

TEST(ModuleLoaderTest, AnUnresolvedDependencyFailsAtOpenNotAtTheCall) {
  auto module = LoadedModule::Open(kDir + "/ptzcal_test_module_unresolved.so");
  ASSERT_FALSE(module.has_value());
  EXPECT_THAT(module.error(), HasSubstr("ptzcal_test_module_unresolved.so"));
  EXPECT_THAT(module.error(), HasSubstr("ptzcal_test_defined_nowhere"));
}

TEST(ModuleLoaderTest, AMissingFileIsAnErrorListingEveryPathTried) {
  auto path = FindModule("ptzcal_absent.so", {"/nonexistent/a", kDir});
  ASSERT_FALSE(path.has_value());
  EXPECT_THAT(path.error(), HasSubstr("/nonexistent/a/ptzcal_absent.so"));
  EXPECT_THAT(path.error(), HasSubstr(kDir + "/ptzcal_absent.so"));
  auto module = LoadedModule::Open("/nonexistent/a/ptzcal_absent.so");
  ASSERT_FALSE(module.has_value());
  EXPECT_THAT(module.error(), HasSubstr("/nonexistent/a/ptzcal_absent.so"));
}

TEST(ModuleLoaderTest, ASymbolOfAClosedModuleIsAnError) {
  LoadedModule module;
  EXPECT_FALSE(module.is_open());
  EXPECT_FALSE(module.Address("anything").has_value());
}

TEST(ModuleLoaderTest, TheEnvironmentOverrideIsTheOnlyDirectorySearched) {
  ASSERT_EQ(setenv("PTZCAL_TEST_MODULE_OVERRIDE", "/override/dir", 1), 0);
  EXPECT_EQ(ModuleSearchDirs("PTZCAL_TEST_MODULE_OVERRIDE"),
            std::vector<std::string>{"/override/dir"});
  ASSERT_EQ(unsetenv("PTZCAL_TEST_MODULE_OVERRIDE"), 0);
  const std::vector<std::string> dirs = ModuleSearchDirs("PTZCAL_TEST_MODULE_OVERRIDE");
  // Without it: the install directory beside the executable, the configured one, the build tree's.
  ASSERT_GE(dirs.size(), 2u);
  EXPECT_EQ(dirs.back(), std::string(PTZCAL_BINARY_DIR) + "/modules");
  for (const std::string& dir : dirs) EXPECT_NE(dir, "/override/dir");
}

TEST(ModuleLoaderTest, ASystemLibraryOpensBySoname) {
  auto libm = LoadedModule::Open("libm.so.6");
  ASSERT_TRUE(libm.has_value()) << libm.error();
  auto cos_fn = libm->Symbol<double(double)>("cos");
  ASSERT_TRUE(cos_fn.has_value()) << cos_fn.error();
  EXPECT_DOUBLE_EQ((*cos_fn)(0.0), 1.0);
}

}  // namespace
}  // namespace ptzcal
