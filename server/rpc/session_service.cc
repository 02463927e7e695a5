#include "server/common/input_text.h"
#include "server/core/hand_mapping.h"
#include "server/rpc/auth/authorizer.h"
#include "server/rpc/capture_server.h"
#include "server/rpc/services.h"

namespace democap::rpc {

using grpc::ServerContext;

grpc::Status SessionServiceImpl::CreateSession(ServerContext* ctx,
                                               const democap::v1::CreateSessionRequest* req,
                                               democap::v1::Session* out) {
  auto r = m_->Create(*req);
  if (!r.ok()) return ToGrpc(r.status());
  *out = std::move(r).value();
  RecordAudit(m_, *ctx, "create", out->id(), out->assembly());
  return grpc::Status::OK;
}

grpc::Status SessionServiceImpl::GetSession(ServerContext* ctx,
                                            const democap::v1::GetSessionRequest* req,
                                            democap::v1::Session* out) {
  if (auto id = ParseSessionId(req->id(), "id"); !id.ok()) return ToGrpc(id.status());
  if (auto scope = auth::CheckSessionScope(*ctx, req->id()); !scope.ok()) return scope;
  auto r = m_->Get(req->id());
  if (!r.ok()) return ToGrpc(r.status());
  *out = std::move(r).value();
  return grpc::Status::OK;
}

grpc::Status SessionServiceImpl::ListSessions(ServerContext*,
                                              const democap::v1::ListSessionsRequest* req,
                                              democap::v1::ListSessionsResponse* out) {
  auto r = m_->List(*req);
  if (!r.ok()) return ToGrpc(r.status());
  *out = std::move(r).value();
  return grpc::Status::OK;
}

grpc::Status SessionServiceImpl::EndSession(ServerContext* ctx,
                                            const democap::v1::EndSessionRequest* req,
                                            democap::v1::Session* out) {
  if (auto id = ParseSessionId(req->id(), "id"); !id.ok()) return ToGrpc(id.status());
  auto r = m_->End(req->id());
  if (!r.ok()) return ToGrpc(r.status());
  *out = std::move(r).value();
  RecordAudit(m_, *ctx, "end", out->id(), std::to_string(out->frame_count()) + " frames");
  return grpc::Status::OK;
}

grpc::Status SessionServiceImpl::ListAssemblies(ServerContext*,
                                                const democap::v1::ListAssembliesRequest*,
                                                democap::v1::ListAssembliesResponse* out) {
  for (const auto& model : m_->catalog().All()) {
    auto* a = out->add_assemblies();
    *a = model->proto;
    for (auto& c : *a->mutable_classes()) {
      c.clear_vertices_m();
      c.clear_indices();
    }
  }
  return grpc::Status::OK;
}

grpc::Status SessionServiceImpl::GetAssembly(ServerContext*,
                                             const democap::v1::GetAssemblyRequest* req,
                                             democap::v1::Assembly* out) {
  if (req->name().empty()) return ToGrpc(InvalidArgument("name: missing assembly name"));
  if (Status t = CheckText(req->name(), "name"); !t.ok()) return ToGrpc(t);
  auto model = m_->catalog().Find(req->name());
  if (!model.ok()) return ToGrpc(model.status());
  *out = (*model)->proto;
  return grpc::Status::OK;
}

grpc::Status SessionServiceImpl::SetHandMapping(grpc::ServerContext*,
                                                const democap::v1::SetHandMappingRequest* req,
                                                democap::v1::SetHandMappingResponse* out) {
  if (auto id = ParseSessionId(req->session_id(), "session_id"); !id.ok())
    return ToGrpc(id.status());
  if (!req->has_mapping()) return ToGrpc(InvalidArgument("mapping: missing"));
  auto mapping = core::ResolveHandMapping(req->mapping(), "mapping.");
  if (!mapping.ok()) return ToGrpc(mapping.status());
  auto session = m_->FindLive(req->session_id());
  if (!session.ok()) return ToGrpc(session.status());
  if (Status s = (*session)->SetHandMapping(*mapping); !s.ok()) return ToGrpc(s);
  *out->mutable_mapping() = *mapping;
  return grpc::Status::OK;
}

}  // namespace democap::rpc
