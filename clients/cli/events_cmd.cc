// democap events [--type KIND]... [--assembly NAME] [--since DATE] [--until DATE]: events across
// every stored and live session (ArchiveService.QueryEvents), oldest first, paged.
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <sstream>

#include "clients/cli/cli_common.h"
#include "democap/v1/archive.grpc.pb.h"

namespace democap::cli {
namespace {

// "refused" or "REFUSED" or "EVENT_KIND_REFUSED" -> the kind; 0 when unknown.
democap::v1::EventKind ParseKind(std::string name) {
  for (auto& c : name) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  if (name.rfind("EVENT_KIND_", 0) != 0) name = "EVENT_KIND_" + name;
  democap::v1::EventKind kind = democap::v1::EVENT_KIND_UNSPECIFIED;
  if (!democap::v1::EventKind_Parse(name, &kind)) return democap::v1::EVENT_KIND_UNSPECIFIED;
  return kind;
}

std::string KindName(democap::v1::EventKind kind) {
  return democap::v1::EventKind_Name(kind).substr(std::string("EVENT_KIND_").size());
}

std::string KnownKinds() {
  std::string all;
  for (int k = democap::v1::EventKind_MIN + 1; k <= democap::v1::EventKind_MAX; ++k)
    if (democap::v1::EventKind_IsValid(k))
      all += (all.empty() ? "" : ", ") + KindName(static_cast<democap::v1::EventKind>(k));
  return all;
}

}  // namespace

int RunEvents(int argc, char** argv) {
  Flags f(
      "democap events [--type KIND[,KIND...]] [--assembly NAME] [--since DATE] [--until DATE] "
      "[--limit N]",
      "Lists the events of every session (stored or live), oldest first, e.g.\n"
      "democap events --type REFUSED --assembly airplane. Columns: wall time of the tick,\n"
      "session, tick, kind, hand, parts, mate, detail.");
  AddServerFlag(&f);
  f.Add("type", "KIND", "", "only these kinds, comma-separated (e.g. REFUSED,ASSEMBLED)");
  f.Add("assembly", "NAME", "", "only sessions of this assembly");
  f.Add("since", "DATE", "", "only events after DATE (YYYY-MM-DD[THH:MM:SS], UTC)");
  f.Add("until", "DATE", "", "only events before DATE");
  f.Add("limit", "N", "1000", "at most N events in all (1..1000000)");
  if (int rc = ParseOrExit("events", &f, argc, argv, 2); rc >= 0) return rc;
  if (!f.positionals().empty())
    return Fail("events", "takes no positional arguments (see --help)"), kExitUsage;
  democap::v1::QueryEventsRequest req;
  if (!f.Get("type").empty()) {
    std::stringstream list(f.Get("type"));
    for (std::string name; std::getline(list, name, ',');) {
      const auto kind = ParseKind(name);
      if (kind == democap::v1::EVENT_KIND_UNSPECIFIED)
        return Fail("events", "--type: '" + name + "' is not an event kind (" + KnownKinds() + ")"),
               kExitUsage;
      req.add_kinds(kind);
    }
  }
  req.set_assembly(f.Get("assembly"));
  for (const char* name : {"since", "until"}) {
    if (f.Get(name).empty()) continue;
    auto us = ParseDate(f.Get(name));
    if (!us.ok())
      return Fail("events", std::string("--") + name + ": " + us.status().message()), kExitUsage;
    auto* ts = std::string(name) == "since" ? req.mutable_after() : req.mutable_before();
    ts->set_seconds(*us / 1'000'000);
  }
  if (req.has_after() && req.has_before() && req.before().seconds() <= req.after().seconds())
    return Fail("events", "--until: not later than --since"), kExitUsage;
  auto limit = f.GetInt("limit");
  if (!limit.ok() || *limit < 1 || *limit > 1'000'000)
    return Fail("events", "--limit: must be an integer in 1..1000000"), kExitUsage;
  auto stub = democap::v1::ArchiveService::NewStub(Connect(f));
  democap::v1::QueryEventsResponse all;
  for (int64_t left = *limit; left > 0;) {
    req.set_page_size(static_cast<int32_t>(std::min<int64_t>(left, 1000)));
    democap::v1::QueryEventsResponse page;
    grpc::ClientContext ctx;
    auto st = stub->QueryEvents(&ctx, req, &page);
    if (!st.ok()) return FailRpc("events", st, f);
    left -= page.events_size();
    for (auto& e : *page.mutable_events()) *all.add_events() = std::move(e);
    if (page.next_page_token().empty()) break;
    req.set_page_token(page.next_page_token());
    all.set_next_page_token(left > 0 ? "" : page.next_page_token());
  }
  if (f.GetBool("json")) {
    std::printf("%s\n", ToJson(all).c_str());
    return kExitOk;
  }
  std::printf("%-20s %-7s %7s %-18s %-6s %-24s %-8s %s\n", "TIME", "SESSION", "TICK", "KIND",
              "HAND", "PARTS", "MATE", "DETAIL");
  for (const auto& hit : all.events()) {
    const auto& e = hit.event();
    const std::string hand = e.hand() == democap::v1::HAND_SIDE_LEFT    ? "left"
                             : e.hand() == democap::v1::HAND_SIDE_RIGHT ? "right"
                                                                        : "-";
    const std::string parts =
        e.part().empty() ? "-" : e.part() + (e.other_part().empty() ? "" : "+" + e.other_part());
    std::printf("%-20s %-7s %7lld %-18s %-6s %-24s %-8s %s\n",
                FormatTime(hit.time().seconds() * 1'000'000 + hit.time().nanos() / 1000).c_str(),
                hit.session_id().c_str(), static_cast<long long>(e.tick()),
                KindName(e.kind()).c_str(), hand.c_str(), parts.c_str(),
                e.mate().empty() ? "-" : e.mate().c_str(), e.detail().c_str());
  }
  if (!all.next_page_token().empty())
    std::fprintf(stderr, "democap events: stopped at --limit %lld; more events match\n",
                 static_cast<long long>(*limit));
  return kExitOk;
}

}  // namespace democap::cli
