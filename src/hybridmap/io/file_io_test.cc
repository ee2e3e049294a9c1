#include "hybridmap/io/file_io.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "hybridmap/io/io_test_util.h"

namespace hybridmap {
namespace {

using testing::ReadFile;
using testing::ScopedFileSizeLimit;
using testing::TempDir;
namespace fs = std::filesystem;

size_t Entries(const fs::path& dir) {
  size_t n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++n;
  return n;
}

TEST(FileIoTest, WriteFileBytesWritesAndNamesTheFileOnError) {
  TempDir dir;
  ASSERT_TRUE(WriteFileBytes(dir / "a.bin", "hello").ok());
  EXPECT_EQ(ReadFile(dir / "a.bin"), "hello");
  HM_EXPECT_ERROR_CONTAINS(WriteFileBytes(dir / "missing" / "a.bin", "x"), "missing/a.bin");
}

TEST(FileIoTest, AFullDiskFailsTheWriteWithTheSystemsReason) {
  TempDir dir;
  const std::string big(64 << 10, 'x');
  ScopedFileSizeLimit full(4096);
  const Status s = WriteFileBytes(dir / "big.bin", big);
  HM_EXPECT_ERROR_CONTAINS(s, "big.bin");
  HM_EXPECT_ERROR_CONTAINS(s, "File too large");
}

TEST(FileIoTest, AFailedAtomicWriteLeavesThePreviousContent) {
  TempDir dir;
  ASSERT_TRUE(WriteFileAtomic(dir / "stats.json", "{\"old\": 1}\n").ok());
  {
    ScopedFileSizeLimit full(4096);
    HM_EXPECT_ERROR_CONTAINS(WriteFileAtomic(dir / "stats.json", std::string(64 << 10, ' ')),
                             "stats.json");
  }
  EXPECT_EQ(ReadFile(dir / "stats.json"), "{\"old\": 1}\n");
  EXPECT_EQ(Entries(dir.path()), 1u) << "a temporary file was left behind";
  ASSERT_TRUE(WriteFileAtomic(dir / "stats.json", "new").ok());
  EXPECT_EQ(ReadFile(dir / "stats.json"), "new");
  EXPECT_EQ(Entries(dir.path()), 1u);
}

TEST(FileIoTest, AnOutputSetReplacesTheWholeSetAndWritesTheManifestLast) {
  TempDir dir;
  {
    StatusOr<OutputSet> set = OutputSet::Begin(dir / "session-1");
    ASSERT_TRUE(set.ok()) << set.status().ToString();
    ASSERT_TRUE(WriteFileBytes(set->staging() / "mesh.ply", "mesh 1").ok());
    ASSERT_TRUE(WriteFileBytes(set->staging() / "octree.bt", "octree 1").ok());
    // Nothing is in place before the commit.
    EXPECT_FALSE(fs::exists(dir / "session-1" / "mesh.ply"));
    StatusOr<std::vector<std::string>> names = set->Commit();
    ASSERT_TRUE(names.ok()) << names.status().ToString();
    EXPECT_EQ(*names, (std::vector<std::string>{"mesh.ply", "octree.bt"}));
  }
  const fs::path out = dir / "session-1";
  EXPECT_EQ(ReadFile(out / "mesh.ply"), "mesh 1");
  EXPECT_EQ(Entries(out), 3u) << "the staging folder was left behind";
  const nlohmann::json manifest = nlohmann::json::parse(ReadFile(out / OutputSet::kManifest));
  ASSERT_EQ(manifest["files"].size(), 2u);
  EXPECT_EQ(manifest["files"][0]["name"], "mesh.ply");
  EXPECT_EQ(manifest["files"][0]["bytes"], 6);
  EXPECT_EQ(manifest["files"][1]["name"], "octree.bt");

  // A second save that fails halfway (the disk fills while writing the octree) changes nothing.
  {
    StatusOr<OutputSet> set = OutputSet::Begin(out);
    ASSERT_TRUE(set.ok());
    ASSERT_TRUE(WriteFileBytes(set->staging() / "mesh.ply", "mesh 2").ok());
    ScopedFileSizeLimit full(4096);
    EXPECT_FALSE(WriteFileBytes(set->staging() / "octree.bt", std::string(64 << 10, 'o')).ok());
  }  // never committed
  EXPECT_EQ(ReadFile(out / "mesh.ply"), "mesh 1");
  EXPECT_EQ(ReadFile(out / "octree.bt"), "octree 1");
  EXPECT_TRUE(fs::exists(out / OutputSet::kManifest));
  EXPECT_EQ(Entries(out), 3u);
}

TEST(FileIoTest, AStagingFolderOfAKilledSaveIsRemovedByTheNext) {
  TempDir dir;
  fs::create_directories(dir / "out" / ".saving-1-0");
  testing::WriteFile(dir / "out" / ".saving-1-0" / "mesh.ply", "half");
  StatusOr<OutputSet> set = OutputSet::Begin(dir / "out");
  ASSERT_TRUE(set.ok());
  ASSERT_TRUE(WriteFileBytes(set->staging() / "mesh.ply", "whole").ok());
  ASSERT_TRUE(set->Commit().ok());
  EXPECT_FALSE(fs::exists(dir / "out" / ".saving-1-0"));
  EXPECT_EQ(ReadFile(dir / "out" / "mesh.ply"), "whole");
}

}  // namespace
}  // namespace hybridmap

namespace hybridmap {
namespace {

TEST(NaturalNameLessTest, DigitsCompareByValue) {
  EXPECT_TRUE(NaturalNameLess("frame-9.png", "frame-10.png"));
  EXPECT_FALSE(NaturalNameLess("frame-10.png", "frame-9.png"));
  EXPECT_TRUE(NaturalNameLess("a007", "a8"));  // leading zeros do not count
  EXPECT_TRUE(NaturalNameLess("a", "b"));
  EXPECT_TRUE(NaturalNameLess("img", "img1"));  // a prefix first
  EXPECT_FALSE(NaturalNameLess("x1", "x1"));
}

}  // namespace
}  // namespace hybridmap
