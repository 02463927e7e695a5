// ArchiveService.ExportHdf5: stored sessions as one robomimic-layout HDF5
// file (server/export/hdf5_dataset.h, docs/hdf5.md).
//
// The server writes the file to a temporary path, reading each session's
// frames from SQLite one at a time into the writer's 1024-row blocks, then
// streams the finished file's bytes. Why not stream as it is written: an
// HDF5 file is not written front to back (chunk B-trees, the object headers
// and the superblock's end-of-file are updated after the data), so no prefix
// of it is final until H5Fclose; and building it on the client would put
// libhdf5 and the layout in every client. Memory stays one block per dataset
// plus one 256 KB chunk, whatever the number of sessions.
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>

#include "server/export/hdf5_dataset.h"
#include "server/rpc/capture_server.h"
#include "server/rpc/services.h"

namespace democap::rpc {
namespace {

constexpr size_t kChunkBytes = 256 * 1024;
constexpr int kMaxSessions = 10000;

// A temporary file removed when this goes out of scope.
class TempFile {
 public:
  static Result<TempFile> Make() {
    std::error_code ec;  // the throwing overload would escape the handler
    const auto dir = std::filesystem::temp_directory_path(ec);
    if (ec)
      return IoError(
          "cannot create a temporary file like 'democap-export-XXXXXX.h5': no "
          "temporary directory (" +
          ec.message() + ")");
    std::string pattern = (dir / "democap-export-XXXXXX.h5").string();
    const int fd = ::mkstemps(pattern.data(), 3);
    if (fd < 0)
      return IoError("cannot create a temporary file like '" + pattern +
                     "': " + std::strerror(errno));
    ::close(fd);
    TempFile t;
    t.path_ = pattern;
    return t;
  }
  TempFile() = default;
  TempFile(TempFile&& o) noexcept : path_(std::move(o.path_)) { o.path_.clear(); }
  TempFile& operator=(TempFile&&) = delete;
  ~TempFile() {
    if (!path_.empty()) std::remove(path_.c_str());
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

std::string Field(int i) { return "session_ids[" + std::to_string(i) + "]"; }

// The sessions, checked: each stored and ended, all of one assembly.
Result<std::vector<democap::v1::Session>> CheckSessions(core::SessionManager* m,
                                                        const democap::v1::ExportHdf5Request& req) {
  if (req.session_ids_size() == 0) return InvalidArgument("session_ids: empty; name a session");
  if (req.session_ids_size() > kMaxSessions)
    return InvalidArgument("session_ids: " + std::to_string(req.session_ids_size()) +
                           " sessions, at most " + std::to_string(kMaxSessions));
  std::vector<democap::v1::Session> out;
  std::map<int64_t, int> seen;
  for (int i = 0; i < req.session_ids_size(); ++i) {
    auto id = core::SessionManager::ParseId(req.session_ids(i), Field(i).c_str());
    if (!id.ok()) return id.status();
    if (auto [it, fresh] = seen.emplace(*id, i); !fresh)
      return InvalidArgument(Field(i) + ": session " + req.session_ids(i) + " repeats " +
                             Field(it->second));
    auto s = m->Get(req.session_ids(i));
    if (!s.ok()) return Status(s.status().code(), Field(i) + ": " + s.status().message());
    if (s->status() == democap::v1::SESSION_STATUS_LIVE)
      return FailedPrecondition(Field(i) + ": session " + s->id() +
                                " is live; end it before exporting it");
    if (!out.empty() && s->assembly() != out[0].assembly())
      return InvalidArgument(Field(i) + ": session " + s->id() + " is of assembly '" +
                             s->assembly() + "', session_ids[0]'s of '" + out[0].assembly() +
                             "'; one file holds one assembly");
    out.push_back(std::move(s).value());
  }
  return out;
}

Result<exporter::Hdf5Options> CheckOptions(const democap::v1::ExportHdf5Request& req) {
  exporter::Hdf5Options o;
  const double f = req.valid_fraction();
  if (!std::isfinite(f) || f < 0 || f >= 1)
    return InvalidArgument("valid_fraction: " + std::to_string(f) + " outside [0, 1)");
  o.valid_fraction = f;
  if (req.compression_level() < 0 || req.compression_level() > 9)
    return InvalidArgument("compression_level: " + std::to_string(req.compression_level()) +
                           " outside 1..9 (0: default 4)");
  if (req.compression_level() > 0) o.deflate_level = req.compression_level();
  o.split_seed = req.split_seed();
  return o;
}

// Writes the sessions to `path`; UNAVAILABLE when the client cancelled.
Status WriteDataset(core::SessionManager* m, grpc::ServerContext* ctx,
                    const std::vector<democap::v1::Session>& sessions,
                    const democap::v1::Assembly& assembly, const exporter::Hdf5Options& options,
                    const std::string& path, int* demos, int64_t* samples) {
  auto writer = exporter::Hdf5DatasetWriter::Create(path, assembly, options);
  if (!writer.ok()) return writer.status();
  for (const auto& session : sessions) {
    const int64_t sid = std::stoll(session.id());
    std::vector<democap::v1::Event> events;
    Status parse;
    DEMOCAP_RETURN_IF_ERROR(m->db().ReadEvents(sid, {}, [&](const storage::EventRecord& rec) {
      if (!events.emplace_back().ParseFromString(rec.data))
        parse = Internal("session " + session.id() + ": stored event of tick " +
                         std::to_string(rec.tick) + " does not parse");
      return parse.ok();
    }));
    DEMOCAP_RETURN_IF_ERROR(parse);
    DEMOCAP_RETURN_IF_ERROR((*writer)->BeginDemo(session, events));
    Status frame_status;
    democap::v1::Frame f;
    DEMOCAP_RETURN_IF_ERROR(m->db().ReadFrames(sid, 0, -1, [&](const storage::FrameRecord& rec) {
      if (ctx->IsCancelled()) {
        frame_status = Status(Code::kUnavailable, "the client cancelled the export");
      } else if (!f.ParseFromString(rec.data)) {
        frame_status = Internal("session " + session.id() + ": stored frame of tick " +
                                std::to_string(rec.tick) + " does not parse");
      } else {
        frame_status = (*writer)->AddFrame(f);
      }
      return frame_status.ok();
    }));
    DEMOCAP_RETURN_IF_ERROR(frame_status);
    DEMOCAP_RETURN_IF_ERROR((*writer)->EndDemo());
  }
  DEMOCAP_RETURN_IF_ERROR((*writer)->Finish());
  *demos = (*writer)->demos();
  *samples = (*writer)->samples();
  return Status::Ok();
}

}  // namespace

grpc::Status ArchiveServiceImpl::ExportHdf5(grpc::ServerContext* ctx,
                                            const democap::v1::ExportHdf5Request* req,
                                            grpc::ServerWriter<democap::v1::Hdf5Chunk>* out) {
  grpc::Status refusal;
  auto slot = limits_->ArchiveRead(&refusal);
  if (!slot) return refusal;
  auto options = CheckOptions(*req);
  if (!options.ok()) return ToGrpc(options.status());
  auto sessions = CheckSessions(m_, *req);
  if (!sessions.ok()) return ToGrpc(sessions.status());
  auto model = m_->catalog().Find((*sessions)[0].assembly());
  if (!model.ok())
    return ToGrpc(FailedPrecondition("session_ids[0]: the catalog no longer has its assembly: " +
                                     model.status().message()));
  auto tmp = TempFile::Make();
  if (!tmp.ok()) return ToGrpc(tmp.status());
  int demos = 0;
  int64_t samples = 0;
  Status s =
      WriteDataset(m_, ctx, *sessions, (*model)->proto, *options, tmp->path(), &demos, &samples);
  if (!s.ok()) return ToGrpc(s);

  std::ifstream in(tmp->path(), std::ios::binary);
  std::error_code ec;
  const auto size = std::filesystem::file_size(tmp->path(), ec);
  if (!in || ec) return ToGrpc(IoError("cannot read back '" + tmp->path() + "'"));
  democap::v1::Hdf5Chunk chunk;
  chunk.set_total_bytes(static_cast<int64_t>(size));
  chunk.set_demos(demos);
  chunk.set_samples(samples);
  std::string buf(kChunkBytes, '\0');
  int64_t offset = 0;
  while (offset < static_cast<int64_t>(size)) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    const auto n = in.gcount();
    if (n <= 0)
      return ToGrpc(IoError("'" + tmp->path() + "': short read at " + std::to_string(offset)));
    chunk.set_offset(offset);
    chunk.set_data(buf.data(), static_cast<size_t>(n));
    if (ctx->IsCancelled() || !out->Write(chunk)) return grpc::Status::CANCELLED;
    offset += n;
  }
  std::string ids;
  for (const auto& id : req->session_ids()) ids += (ids.empty() ? "" : ",") + id;
  for (const auto& id : req->session_ids())
    RecordAudit(m_, *ctx, "export-hdf5", id, "sessions " + ids);
  return grpc::Status::OK;
}

}  // namespace democap::rpc
