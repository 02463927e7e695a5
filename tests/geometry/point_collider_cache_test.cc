#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <thread>

#include "server/geometry/hash_internal.h"
#include "server/geometry/point_collider.h"
#include "server/geometry/point_collider_cache.h"
#include "tests/geometry/geometry_test_util.h"

namespace democap::geometry {
namespace {

using testing::ScratchDir;

const TriangleMesh& Cube() {
  static const TriangleMesh cube = MakeBox({0.02, 0.02, 0.02});
  return cube;
}

PointCollider Fresh(const PointColliderOptions& options) {
  Result<PointCollider> c = BuildPointCollider(Cube(), options);
  EXPECT_TRUE(c.ok());
  return std::move(c).value();
}

std::string ReadAll(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

TEST(PointColliderCache, BuildsOncePerKeyInMemory) {
  PointColliderCache cache;
  const PointColliderOptions fast{.count = kFastPointCount};
  const Result<const PointCollider*> a = cache.Get(Cube(), fast);
  const Result<const PointCollider*> b = cache.Get(MakeBox({0.02, 0.02, 0.02}), fast);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(*a, *b);  // same entry for an equal mesh
  EXPECT_TRUE(**a == Fresh(fast));
  const Result<const PointCollider*> other_seed = cache.Get(Cube(), {.count = 200, .seed = 2});
  const Result<const PointCollider*> other_mesh = cache.Get(MakeBox({0.02, 0.02, 0.03}), fast);
  ASSERT_TRUE(other_seed.ok() && other_mesh.ok());
  EXPECT_NE(*other_seed, *a);
  EXPECT_NE(*other_mesh, *a);
  const PointColliderCache::Stats s = cache.stats();
  EXPECT_EQ(s.builds, 3);
  EXPECT_EQ(s.memory_hits, 1);
  EXPECT_EQ(s.disk_hits, 0);
}

TEST(PointColliderCache, SecondCacheReadsTheFileTheFirstWrote) {
  const auto dir = ScratchDir() / "colliders";  // created on demand
  const PointColliderOptions options{.count = 300, .seed = 9};
  const std::string file = PointColliderCache::CacheFileName(MeshHash(Cube()), options);
  {
    PointColliderCache writer(dir);
    ASSERT_TRUE(writer.Get(Cube(), options).ok());
    EXPECT_EQ(writer.stats().builds, 1);
    EXPECT_EQ(writer.stats().write_failures, 0);
  }
  ASSERT_TRUE(std::filesystem::exists(dir / file));
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir), {}), 1);  // no temporaries left
  PointColliderCache reader(dir);
  const Result<const PointCollider*> c = reader.Get(Cube(), options);
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(reader.stats().disk_hits, 1);
  EXPECT_EQ(reader.stats().builds, 0);
  EXPECT_TRUE(**c == Fresh(options));  // bit for bit through the file
}

TEST(PointColliderCache, CorruptFilesAreRebuiltNotTrusted) {
  const auto dir = ScratchDir();
  const PointColliderOptions options{.count = 200};
  const auto path = dir / PointColliderCache::CacheFileName(MeshHash(Cube()), options);
  {
    PointColliderCache writer(dir);
    ASSERT_TRUE(writer.Get(Cube(), options).ok());
  }
  const std::string good = ReadAll(path);
  ASSERT_GT(good.size(), 1000u);
  const PointCollider expected = Fresh(options);

  std::string flipped = good;
  flipped[good.size() / 2] ^= 0x10;  // one bit in a centre coordinate
  // A NaN centre with a valid checksum: what a buggy writer could produce.
  // First centre x after the 85-byte header (see point_collider_cache.cc).
  std::string nan_payload = good;
  const uint64_t nan_bits = 0x7ff8000000000000ull;
  for (int i = 0; i < 8; ++i) nan_payload[85 + i] = static_cast<char>(nan_bits >> (8 * i));
  internal::Fnv1a64 checksum;
  checksum.Bytes(nan_payload.data(), nan_payload.size() - 8);
  for (int i = 0; i < 8; ++i) {
    nan_payload[nan_payload.size() - 8 + i] = static_cast<char>(checksum.value() >> (8 * i));
  }
  const struct {
    const char* name;
    std::string bytes;
  } corruptions[] = {
      {"empty", ""},
      {"truncated", good.substr(0, good.size() - 9)},
      {"extended", good + "x"},
      {"bit flip", flipped},
      {"garbage", std::string(good.size(), '\x5a')},
      {"NaN, valid checksum", nan_payload},
  };
  for (const auto& corruption : corruptions) {
    SCOPED_TRACE(corruption.name);
    testing::WriteText(path, corruption.bytes);
    PointColliderCache cache(dir);
    const Result<const PointCollider*> c = cache.Get(Cube(), options);
    ASSERT_TRUE(c.ok());
    EXPECT_TRUE(**c == expected);
    EXPECT_EQ(cache.stats().rejected_files, 1);
    EXPECT_EQ(cache.stats().builds, 1);
    EXPECT_EQ(ReadAll(path), good);  // rewritten
  }
}

TEST(PointColliderCache, AFileForAnotherKeyIsRejected) {
  const auto dir = ScratchDir();
  const PointColliderOptions seed1{.count = 200, .seed = 1};
  const PointColliderOptions seed2{.count = 200, .seed = 2};
  const std::string hash = MeshHash(Cube());
  {
    PointColliderCache writer(dir);
    ASSERT_TRUE(writer.Get(Cube(), seed1).ok());
  }
  // Renamed to seed 2's name: whole and checksummed, but for another key.
  std::filesystem::copy_file(dir / PointColliderCache::CacheFileName(hash, seed1),
                             dir / PointColliderCache::CacheFileName(hash, seed2));
  PointColliderCache cache(dir);
  const Result<const PointCollider*> c = cache.Get(Cube(), seed2);
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(cache.stats().rejected_files, 1);
  EXPECT_TRUE(**c == Fresh(seed2));
  EXPECT_FALSE(**c == Fresh(seed1));
}

TEST(PointColliderCache, AnUnwritableDirectoryIsCountedNotFatal) {
  const auto blocker = ScratchDir() / "not_a_directory";
  testing::WriteText(blocker, "x");
  PointColliderCache cache(blocker);
  const Result<const PointCollider*> c = cache.Get(Cube(), {.count = 100});
  ASSERT_TRUE(c.ok());
  EXPECT_EQ((*c)->centres_m.size(), 100u);
  EXPECT_EQ(cache.stats().write_failures, 1);
}

TEST(PointColliderCache, ConcurrentGetsShareOneEntry) {
  PointColliderCache cache(ScratchDir());
  const PointColliderOptions options{.count = 500};
  constexpr int kThreads = 4;
  std::vector<const PointCollider*> got(kThreads, nullptr);
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      for (int k = 0; k < 3; ++k) {
        const Result<const PointCollider*> c = cache.Get(Cube(), options);
        if (c.ok()) got[t] = *c;
      }
    });
  }
  for (auto& t : threads) t.join();
  for (int t = 0; t < kThreads; ++t) EXPECT_EQ(got[t], got[0]);
  ASSERT_NE(got[0], nullptr);
  const PointColliderCache::Stats s = cache.stats();
  EXPECT_EQ(s.memory_hits + s.disk_hits + s.builds, 3 * kThreads);
  EXPECT_GE(s.builds + s.disk_hits, 1);
  EXPECT_LE(s.builds + s.disk_hits, kThreads);
  EXPECT_EQ(s.rejected_files, 0);  // nobody saw a half-written file
}

TEST(PointColliderCache, RejectsBadOptionsBeforeTouchingTheTable) {
  PointColliderCache cache;
  const Result<const PointCollider*> c =
      cache.Get(Cube(), {.sphere_radius_m = std::numeric_limits<double>::quiet_NaN()});
  EXPECT_EQ(c.status().code(), Code::kInvalidArgument);
  EXPECT_EQ(cache.stats().builds, 0);
}

}  // namespace
}  // namespace democap::geometry
