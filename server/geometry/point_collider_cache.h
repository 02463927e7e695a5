// The point-collider cache (docs/point-collider.md): colliders built once
// per mesh and options, kept in memory and optionally on disk.
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <tuple>

#include "server/common/status.h"
#include "server/geometry/mesh.h"
#include "server/geometry/point_collider.h"

namespace democap::geometry {

// Colliders by (MeshHash(mesh), options, kPointColliderVersion), built once
// per key. In memory always; with a directory also on disk, one binary file
// per key named by CacheFileName. A file that is unreadable, truncated, fails
// its checksum, or whose key or values do not match is rebuilt and
// overwritten, never trusted. Files are written to a temporary name and
// renamed, so a reader (another thread or process) sees a whole file or none.
// Disk errors are not fatal: the collider is still returned and the failure
// counted in stats().
//
// Thread-safe: any number of threads may call Get concurrently. The mutex
// guards the table and the counters only; builds and file I/O run outside it,
// so two threads missing the same key at once may both build (identical
// results, first one stored wins, both get the stored pointer).
class PointColliderCache {
 public:
  PointColliderCache();                                    // memory only
  explicit PointColliderCache(std::filesystem::path dir);  // and files in dir (created on demand)
  PointColliderCache(const PointColliderCache&) = delete;
  PointColliderCache& operator=(const PointColliderCache&) = delete;

  // The collider for mesh and options, built (or read from disk) on the first
  // call for the key. The pointer is owned by the cache and valid until the
  // cache is destroyed (entries are never evicted). Errors as
  // BuildPointCollider's.
  Result<const PointCollider*> Get(const TriangleMesh& mesh, const PointColliderOptions& options);

  struct Stats {
    int64_t memory_hits = 0;
    int64_t disk_hits = 0;
    int64_t builds = 0;
    int64_t rejected_files = 0;  // existed but were corrupt or mismatched
    int64_t write_failures = 0;
  };
  Stats stats() const;

  // e.g. "pc1-3f0c...-n1000-r3f60624dd2f1a9fc-s1.bin" (radius as IEEE-754 bits).
  static std::string CacheFileName(const std::string& mesh_hash,
                                   const PointColliderOptions& options);

 private:
  using Key = std::tuple<std::string, PointColliderOptions>;
  const std::optional<std::filesystem::path> dir_;
  mutable std::mutex mutex_;
  std::map<Key, std::unique_ptr<const PointCollider>> entries_;  // guarded by mutex_
  Stats stats_;                                                  // guarded by mutex_
};

}  // namespace democap::geometry
