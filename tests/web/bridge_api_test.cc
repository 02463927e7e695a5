// The bridge's request parsing: percent-decoding, repeated and unknown
// parameters, integers; errors name the parameter.
#include <gtest/gtest.h>

#include "clients/web/bridge_api.h"
#include "clients/web/page_auth.h"

namespace democap::web::internal {
namespace {

nlohmann::json Body(const Reply& r) { return nlohmann::json::parse(r.body); }

TEST(ParseTarget, DecodesPathAndQuery) {
  std::string path;
  Params params;
  ASSERT_FALSE(
      ParseTarget("/api/sessions?operator=Ann+Lee&assembly=air%70lane&empty=", &path, &params));
  EXPECT_EQ(path, "/api/sessions");
  EXPECT_EQ(params.at("operator"), "Ann Lee");
  EXPECT_EQ(params.at("assembly"), "airplane");
  EXPECT_EQ(params.at("empty"), "");
}

TEST(ParseTarget, RefusesBrokenEscapesAndRepeats) {
  std::string path;
  Params params;
  auto bad = ParseTarget("/api/session?id=%4", &path, &params);
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->status, 400);
  EXPECT_EQ(Body(*bad)["param"], "id");
  params.clear();
  bad = ParseTarget("/api/sessions?limit=1&limit=2", &path, &params);
  ASSERT_TRUE(bad);
  EXPECT_EQ(Body(*bad)["error"], "limit: given more than once");
  params.clear();
  EXPECT_TRUE(ParseTarget("/a%zz", &path, &params));
}

// Found by web_request_fuzz: a parameter name or value that decodes to
// invalid UTF-8, quoted in the error, made json's dump throw and the bridge
// end (std::terminate). Now the reply is JSON with U+FFFD in its place.
TEST(ParseTarget, InvalidUtf8InAnErrorIsReplacedNotThrown) {
  std::string path;
  Params params;
  ASSERT_FALSE(ParseTarget("/api/frames?sessio%FF%FEn=4&from=0", &path, &params));
  auto bad = CheckParams(params, {"session", "from", "to"}, {"session"});
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->status, 400);
  EXPECT_EQ(Body(*bad)["param"], "sessio\xef\xbf\xbd\xef\xbf\xbdn");
  EXPECT_EQ(BadParam("id", "'\xff' is not an id").status, 400);
  EXPECT_TRUE(nlohmann::json::accept(BadParam("id", "'\xff' is not an id").body));
}

TEST(CheckParams, NamesTheUnknownOrMissingParameter) {
  auto bad = CheckParams({{"sesion", "1"}}, {"session", "from", "to"}, {"session"});
  ASSERT_TRUE(bad);
  EXPECT_EQ(Body(*bad)["param"], "sesion");
  EXPECT_EQ(Body(*bad)["error"], "sesion: unknown parameter (this path takes: from, session, to)");
  bad = CheckParams({{"session", ""}}, {"session"}, {"session"});
  ASSERT_TRUE(bad);
  EXPECT_EQ(Body(*bad)["error"], "session: required");
  EXPECT_FALSE(CheckParams({{"session", "3"}}, {"session"}, {"session"}));
}

TEST(ParseInt, WholeStringOnly) {
  EXPECT_EQ(ParseInt("250"), 250);
  EXPECT_EQ(ParseInt("-3"), -3);
  EXPECT_FALSE(ParseInt(""));
  EXPECT_FALSE(ParseInt("12a"));
  EXPECT_FALSE(ParseInt(" 1"));
  EXPECT_FALSE(ParseInt("99999999999999999999"));
}

TEST(PageToken, FromTheAuthorizationHeaderAndTheWebSocketSubprotocols) {
  EXPECT_EQ(TokenFromAuthorization("Bearer view.abc"), "view.abc");
  EXPECT_EQ(TokenFromAuthorization("  bearer   view.abc "), "view.abc");
  EXPECT_EQ(TokenFromAuthorization("Basic dmlldzphYmM="), "");
  EXPECT_EQ(TokenFromAuthorization("Bearer "), "");
  bool v1 = false;
  EXPECT_EQ(TokenFromSubprotocols("democap.v1, democap.bearer.view.abc", &v1), "view.abc");
  EXPECT_TRUE(v1);
  EXPECT_EQ(TokenFromSubprotocols("chat", &v1), "");
  EXPECT_FALSE(v1);
  EXPECT_EQ(TokenFromSubprotocols("democap.bearer.", &v1), "");
}

TEST(PageAuth, ViewerOperatorAdminPassTrackerIs403OthersAre401) {
  std::vector<rpc::auth::TokenEntry> entries;
  std::vector<std::string> secrets;
  for (auto [name, role] :
       {std::pair{"v", rpc::auth::Role::kViewer}, std::pair{"t", rpc::auth::Role::kTracker},
        std::pair{"a", rpc::auth::Role::kAdmin}}) {
    rpc::auth::TokenEntry e;
    e.name = name;
    e.role = role;
    auto token = rpc::auth::MintToken(&e, 1000);  // few rounds: a test
    ASSERT_TRUE(token.ok());
    secrets.push_back(*token);
    entries.push_back(e);
  }
  PageAuth auth(entries);
  EXPECT_FALSE(auth.Check(secrets[0]).has_value());
  EXPECT_FALSE(auth.Check(secrets[0]).has_value());  // the cached answer
  EXPECT_FALSE(auth.Check(secrets[2]).has_value());
  auto tracker = auth.Check(secrets[1]);
  ASSERT_TRUE(tracker);
  EXPECT_EQ(tracker->status, 403);
  EXPECT_NE(tracker->body.find("needs role viewer"), std::string::npos) << tracker->body;
  for (const std::string& bad :
       {std::string(""), std::string("v.0000"), std::string("nobody.1"), std::string("nodot")}) {
    auto r = auth.Check(bad);
    ASSERT_TRUE(r) << bad;
    EXPECT_EQ(r->status, 401) << bad;
    EXPECT_NE(r->body.find("\"param\":\"token\""), std::string::npos) << r->body;
  }
  EXPECT_FALSE(PageAuth().Check("").has_value());  // no tokens file: open
}

// What SIGHUP does to the bridge (WebBridge::ReloadTokens): a token verified
// (and cached) before is refused once the list no longer has it; a new one
// is accepted.
TEST(PageAuth, ReplaceDropsRemovedTokensEvenWhenCached) {
  auto mint = [](const char* name, std::string* token) {
    rpc::auth::TokenEntry e;
    e.name = name;
    e.role = rpc::auth::Role::kViewer;
    auto t = rpc::auth::MintToken(&e, 1000);  // few rounds: a test
    EXPECT_TRUE(t.ok());
    *token = t.ok() ? *t : "";
    return e;
  };
  std::string old_token, new_token;
  const auto old_entry = mint("old", &old_token), new_entry = mint("new", &new_token);
  PageAuth auth({old_entry});
  EXPECT_FALSE(auth.Check(old_token).has_value());  // verified, cached
  ASSERT_TRUE(auth.Check(new_token).has_value());
  auth.Replace({new_entry});
  auto refused = auth.Check(old_token);
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, 401);
  EXPECT_FALSE(auth.Check(new_token).has_value());
  PageAuth open;
  open.Replace({old_entry});
  EXPECT_FALSE(open.Check("").has_value());  // started without tokens: stays open
}

}  // namespace
}  // namespace democap::web::internal
