// PointColliderCache: the table, and the on-disk format of one entry.
//
// File layout, all integers and IEEE-754 doubles little-endian:
//   "DCPCOLL\0"          8-byte magic
//   u32 version          kPointColliderVersion
//   16 bytes             MeshHash of the mesh
//   u32 count, f64 sphere_radius_m, u64 seed      the options
//   f64 radius_m, poisson_radius_m, min_sample_distance_m, min_clearance_m
//   u8  closed_mesh
//   u32 n, then n × (centre xyz, normal xyz, surface point xyz) as f64
//   u64 FNV-1a 64 of every byte before it
#include "server/geometry/point_collider_cache.h"

#include <unistd.h>

#include <atomic>
#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "server/geometry/hash_internal.h"
#include "server/geometry/point_collider.h"

namespace democap::geometry {
namespace {

constexpr char kMagic[8] = {'D', 'C', 'P', 'C', 'O', 'L', 'L', '\0'};

class Writer {
 public:
  void Bytes(const void* p, size_t n) { out_.append(static_cast<const char*>(p), n); }
  void U8(uint8_t v) { out_.push_back(static_cast<char>(v)); }
  void U32(uint32_t v) {
    for (int i = 0; i < 4; ++i) U8(static_cast<uint8_t>(v >> (8 * i)));
  }
  void U64(uint64_t v) {
    for (int i = 0; i < 8; ++i) U8(static_cast<uint8_t>(v >> (8 * i)));
  }
  void F64(double v) { U64(std::bit_cast<uint64_t>(v)); }
  void Vec(const Eigen::Vector3d& v) {
    for (int k = 0; k < 3; ++k) F64(v[k]);
  }
  std::string& bytes() { return out_; }

 private:
  std::string out_;
};

// Reads until something is missing; then ok() is false for good.
class Reader {
 public:
  explicit Reader(const std::string& in) : in_(in) {}
  bool ok() const { return ok_; }
  size_t position() const { return pos_; }
  bool AtEnd() const { return pos_ == in_.size(); }
  bool Bytes(void* p, size_t n) {
    if (!ok_ || in_.size() - pos_ < n) return ok_ = false;
    std::memcpy(p, in_.data() + pos_, n);
    pos_ += n;
    return true;
  }
  uint8_t U8() {
    uint8_t v = 0;
    Bytes(&v, 1);
    return v;
  }
  uint32_t U32() {
    uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v |= static_cast<uint32_t>(U8()) << (8 * i);
    return v;
  }
  uint64_t U64() {
    uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v |= static_cast<uint64_t>(U8()) << (8 * i);
    return v;
  }
  double F64() { return std::bit_cast<double>(U64()); }
  Eigen::Vector3d Vec() {
    const double x = F64();
    const double y = F64();
    const double z = F64();
    return {x, y, z};
  }

 private:
  const std::string& in_;
  size_t pos_ = 0;
  bool ok_ = true;
};

uint64_t Checksum(const std::string& bytes, size_t size) {
  internal::Fnv1a64 h;
  h.Bytes(bytes.data(), size);
  return h.value();
}

std::string Serialize(const std::string& mesh_hash, const PointColliderOptions& options,
                      const PointCollider& c) {
  Writer w;
  w.Bytes(kMagic, sizeof kMagic);
  w.U32(kPointColliderVersion);
  w.Bytes(mesh_hash.data(), mesh_hash.size());
  w.U32(static_cast<uint32_t>(options.count));
  w.F64(options.sphere_radius_m);
  w.U64(options.seed);
  w.F64(c.radius_m);
  w.F64(c.poisson_radius_m);
  w.F64(c.min_sample_distance_m);
  w.F64(c.min_clearance_m);
  w.U8(c.closed_mesh ? 1 : 0);
  w.U32(static_cast<uint32_t>(c.centres_m.size()));
  for (size_t i = 0; i < c.centres_m.size(); ++i) {
    w.Vec(c.centres_m[i]);
    w.Vec(c.normals[i]);
    w.Vec(c.surface_points_m[i]);
  }
  w.U64(Checksum(w.bytes(), w.bytes().size()));
  return std::move(w.bytes());
}

// The collider in `bytes` if it is whole, uncorrupted, for this key and
// plausible; nullopt otherwise. Never trusts a count before checking that
// the bytes are there.
std::optional<PointCollider> Parse(const std::string& bytes, const std::string& mesh_hash,
                                   const PointColliderOptions& options) {
  const size_t fixed = sizeof kMagic + 4 + mesh_hash.size() + 4 + 8 + 8 + 4 * 8 + 1 + 4 + 8;
  const size_t expected = fixed + static_cast<size_t>(options.count) * 9 * 8;
  if (bytes.size() != expected) return std::nullopt;
  Reader r(bytes);
  char magic[sizeof kMagic] = {};
  r.Bytes(magic, sizeof magic);
  if (std::memcmp(magic, kMagic, sizeof kMagic) != 0) return std::nullopt;
  if (r.U32() != kPointColliderVersion) return std::nullopt;
  std::string hash(mesh_hash.size(), '\0');
  r.Bytes(hash.data(), hash.size());
  if (hash != mesh_hash) return std::nullopt;
  if (r.U32() != static_cast<uint32_t>(options.count)) return std::nullopt;
  if (std::bit_cast<uint64_t>(r.F64()) != std::bit_cast<uint64_t>(options.sphere_radius_m)) {
    return std::nullopt;
  }
  if (r.U64() != options.seed) return std::nullopt;
  PointCollider c;
  c.radius_m = r.F64();
  c.poisson_radius_m = r.F64();
  c.min_sample_distance_m = r.F64();
  c.min_clearance_m = r.F64();
  const uint8_t closed = r.U8();
  const uint32_t n = r.U32();
  if (!r.ok() || n != static_cast<uint32_t>(options.count) || closed > 1) return std::nullopt;
  c.closed_mesh = closed == 1;
  for (uint32_t i = 0; i < n; ++i) {
    c.centres_m.push_back(r.Vec());
    c.normals.push_back(r.Vec());
    c.surface_points_m.push_back(r.Vec());
  }
  const size_t payload = r.position();
  const uint64_t checksum = r.U64();
  if (!r.ok() || !r.AtEnd() || checksum != Checksum(bytes, payload)) return std::nullopt;

  // A matching checksum proves the bytes are what some writer wrote; these
  // prove that what it wrote is a collider for these options.
  const double radius = options.sphere_radius_m;
  if (c.radius_m != radius || !(c.poisson_radius_m > 0.0) || !std::isfinite(c.poisson_radius_m) ||
      !(c.min_sample_distance_m >= 0.0) || !(c.min_clearance_m >= 0.0) ||
      !(c.min_clearance_m <= radius * (1.0 + 1e-9))) {
    return std::nullopt;
  }
  for (uint32_t i = 0; i < n; ++i) {
    if (!c.centres_m[i].allFinite() || !c.surface_points_m[i].allFinite() ||
        !c.normals[i].allFinite() || std::abs(c.normals[i].norm() - 1.0) > 1e-9) {
      return std::nullopt;
    }
  }
  return c;
}

bool ReadFile(const std::filesystem::path& path, std::string* out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  std::ostringstream s;
  s << in.rdbuf();
  if (in.bad()) return false;
  *out = std::move(s).str();
  return true;
}

// Whole file or nothing: write a temporary beside it, then rename over it.
bool WriteFileAtomically(const std::filesystem::path& path, const std::string& bytes) {
  static std::atomic<uint64_t> counter{0};
  std::error_code ec;
  std::filesystem::create_directories(path.parent_path(), ec);
  if (ec) return false;
  std::filesystem::path tmp = path;
  tmp += ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter.fetch_add(1));
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) {
      std::filesystem::remove(tmp, ec);
      return false;
    }
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    return false;
  }
  return true;
}

}  // namespace

PointColliderCache::PointColliderCache() = default;

PointColliderCache::PointColliderCache(std::filesystem::path dir) : dir_(std::move(dir)) {}

std::string PointColliderCache::CacheFileName(const std::string& mesh_hash,
                                              const PointColliderOptions& options) {
  return "pc" + std::to_string(kPointColliderVersion) + "-" + mesh_hash + "-n" +
         std::to_string(options.count) + "-r" +
         internal::Hex64(std::bit_cast<uint64_t>(options.sphere_radius_m)) + "-s" +
         std::to_string(options.seed) + ".bin";
}

PointColliderCache::Stats PointColliderCache::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

Result<const PointCollider*> PointColliderCache::Get(const TriangleMesh& mesh,
                                                     const PointColliderOptions& options) {
  // Before the options become a map key: a NaN radius would break its order.
  DEMOCAP_RETURN_IF_ERROR(ValidatePointColliderOptions(options));
  const std::string hash = MeshHash(mesh);
  Key key{hash, options};
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (const auto it = entries_.find(key); it != entries_.end()) {
      ++stats_.memory_hits;
      return it->second.get();
    }
  }

  std::optional<PointCollider> collider;
  bool rejected = false;
  bool write_failed = false;
  std::filesystem::path file;
  if (dir_) {
    file = *dir_ / CacheFileName(hash, options);
    std::string bytes;
    if (ReadFile(file, &bytes)) {
      collider = Parse(bytes, hash, options);
      rejected = !collider.has_value();
    }
  }
  const bool from_disk = collider.has_value();
  if (!from_disk) {
    Result<PointCollider> built = BuildPointCollider(mesh, options);
    if (!built.ok()) return built.status();
    collider = std::move(built).value();
    if (dir_) write_failed = !WriteFileAtomically(file, Serialize(hash, options, *collider));
  }

  std::lock_guard<std::mutex> lock(mutex_);
  (from_disk ? stats_.disk_hits : stats_.builds)++;
  if (rejected) ++stats_.rejected_files;
  if (write_failed) ++stats_.write_failures;
  auto [it, inserted] =
      entries_.try_emplace(std::move(key), std::make_unique<const PointCollider>(*collider));
  return it->second.get();
}

}  // namespace democap::geometry
