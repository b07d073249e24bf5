// Bad input against a real daemon: every case gets a 4xx problem+json (with the JSON pointer of
// the offending field where there is one) and the daemon stays healthy.
#include <map>

#include "integration/daemon.hpp"

using namespace colonsim::testing;

namespace {

class BadInput : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(make_temp_dir("badinput"));
    daemon_ = new Daemon(*dir_, {"--fake-runner"});
    ASSERT_TRUE(daemon_->start()) << daemon_->log();
  }
  static void TearDownTestSuite() {
    EXPECT_EQ(daemon_->stop(SIGINT), 0);
    delete daemon_;
    fs::remove_all(*dir_);
    delete dir_;
  }
  void TearDown() override {
    ASSERT_TRUE(daemon_->alive()) << daemon_->log();
    EXPECT_EQ(daemon_->get("/api/v1/health").first, 200);
  }
  /// POSTs `body` and checks a 4xx problem+json with `status` (and `pointer` when given).
  static void expect_rejected(const std::string& path, const std::string& body, int status,
                              const std::string& pointer = "") {
    auto [st, j] = daemon_->post(path, body);
    EXPECT_EQ(st, status) << body << " -> " << j.dump();
    EXPECT_TRUE(is_problem(j, status)) << j.dump();
    if (!pointer.empty()) {
      EXPECT_TRUE(has_pointer(j, pointer)) << body << " -> " << j.dump();
    }
  }
  static fs::path* dir_;
  static Daemon* daemon_;
};
fs::path* BadInput::dir_ = nullptr;
Daemon* BadInput::daemon_ = nullptr;

}  // namespace

TEST_F(BadInput, MalformedJsonIs400) {
  expect_rejected("/api/v1/jobs", R"({"scope": "UTC", "beta_deg": )", 400);
  expect_rejected("/api/v1/jobs", "not json at all", 400);
  expect_rejected("/api/v1/jobs", "{\"scope\": \"UTC\"} trailing", 400);
  expect_rejected("/api/v1/studies", "{", 400);
}

TEST_F(BadInput, EmptyBodyIs400) {
  expect_rejected("/api/v1/jobs", "", 400);
  expect_rejected("/api/v1/jobs", "   \n", 400);
}

TEST_F(BadInput, NaNAndInfinityAreNotJson) {
  expect_rejected("/api/v1/jobs", R"({"scope": "UTC", "beta_deg": NaN, "material": "he2019"})",
                  400);
  expect_rejected("/api/v1/jobs", R"({"scope": "UTC", "beta_deg": Infinity, "material": "he2019"})",
                  400);
  // A literal that overflows a double is rejected by the JSON reader.
  expect_rejected("/api/v1/jobs", R"({"scope": "UTC", "beta_deg": 1e999, "material": "he2019"})",
                  400);
}

TEST_F(BadInput, WrongTypesNameTheField) {
  expect_rejected("/api/v1/jobs", R"({"scope": "UTC", "beta_deg": "30", "material": "he2019"})",
                  422, "/beta_deg");
  expect_rejected("/api/v1/jobs", R"({"scope": 7, "beta_deg": 30, "material": "he2019"})", 422,
                  "/scope");
  expect_rejected(
      "/api/v1/jobs",
      R"({"scope": "UTC", "beta_deg": 30, "material": "he2019", "output": {"vtk": "yes"}})", 422,
      "/output/vtk");
  expect_rejected("/api/v1/jobs",
                  R"({"scope": "UTC", "beta_deg": 30, "material": "he2019", "motion": {}})", 422,
                  "/motion");
  expect_rejected("/api/v1/jobs", R"([1, 2, 3])", 422, "");
  expect_rejected("/api/v1/jobs", R"("UTC")", 422, "");
}

TEST_F(BadInput, OutOfRangeBetaAndDiameter) {
  expect_rejected("/api/v1/jobs", R"({"scope": "UTC", "beta_deg": 61, "material": "he2019"})", 422,
                  "/beta_deg");
  expect_rejected("/api/v1/jobs", R"({"scope": "UTC", "beta_deg": -1, "material": "he2019"})", 422,
                  "/beta_deg");
  expect_rejected("/api/v1/jobs",
                  R"({"scope": {"diameter_mm": 0.5}, "beta_deg": 0, "material": "he2019"})", 422,
                  "/scope/diameter_mm");
  expect_rejected("/api/v1/jobs",
                  R"({"scope": {"diameter_mm": 31}, "beta_deg": 0, "material": "he2019"})", 422,
                  "/scope/diameter_mm");
  expect_rejected(
      "/api/v1/jobs",
      R"({"scope": "UTC", "beta_deg": 0, "material": "he2019", "colon": {"inner_diameter_mm": 5}})",
      422, "/colon/inner_diameter_mm");
}

TEST_F(BadInput, UnknownScopeAndMaterial) {
  expect_rejected("/api/v1/jobs", R"({"scope": "XDC", "beta_deg": 0, "material": "he2019"})", 422,
                  "/scope");
  expect_rejected("/api/v1/jobs", R"({"scope": "UTC", "beta_deg": 0, "material": "steel"})", 422,
                  "/material");
  expect_rejected("/api/v1/jobs",
                  R"({"scope": "UTC", "beta_deg": 0, "material": "calibration:nope"})", 422,
                  "/material");
  expect_rejected(
      "/api/v1/jobs",
      R"({"scope": "UTC", "beta_deg": 0, "material": {"model": "ogden", "c10_pa": 1, "c01_pa": 1, "c11_pa": 1}})",
      422, "/material/model");
}

TEST_F(BadInput, UnknownFieldsAreRejectedWhereverTheyAre) {
  expect_rejected("/api/v1/jobs",
                  R"({"scope": "UTC", "beta_deg": 0, "material": "he2019", "speed": 3})", 422,
                  "/speed");
  expect_rejected(
      "/api/v1/jobs",
      R"({"scope": {"diameter_mm": 9, "colour": "red"}, "beta_deg": 0, "material": "he2019"})", 422,
      "/scope/colour");
  expect_rejected(
      "/api/v1/jobs",
      R"({"scope": "UTC", "beta_deg": 0, "material": "he2019", "motion": [{"t_s": 0, "velocity_mm_s": 1, "x": 1}]})",
      422, "/motion/0/x");
  expect_rejected("/api/v1/studies", R"({"preset": "he2019-table1", "extra": 1})", 422, "/extra");
}

TEST_F(BadInput, MissingRequiredFields) {
  expect_rejected("/api/v1/jobs", R"({})", 422, "/scope");
  expect_rejected("/api/v1/jobs", R"({"scope": "UTC", "material": "he2019"})", 422, "/beta_deg");
  expect_rejected("/api/v1/studies", R"({})", 422, "/scopes");
  expect_rejected("/api/v1/studies", R"({"preset": "paper-2"})", 422, "/preset");
}

TEST_F(BadInput, BodyOverTheLimitIs413) {
  const std::string big(9u << 20, ' ');
  auto [st, j] = daemon_->post("/api/v1/jobs", "{\"scope\": \"UTC\"" + big + "}");
  EXPECT_EQ(st, 413);
  EXPECT_TRUE(is_problem(j, 413)) << j.dump();
}

TEST_F(BadInput, DeeplyNestedJsonIsRejectedWithoutCrashing) {
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  expect_rejected("/api/v1/jobs", deep, 400);
  expect_rejected("/api/v1/jobs",
                  "{\"scope\": " + std::string(5000, '[') + std::string(5000, ']') + "}", 400);
}

TEST_F(BadInput, UnknownJobOrStudyIdIs404) {
  for (const char* p :
       {"/api/v1/jobs/424242", "/api/v1/jobs/abc", "/api/v1/jobs/424242/result",
        "/api/v1/jobs/424242/energies", "/api/v1/jobs/424242/deformation",
        "/api/v1/jobs/424242/mesh", "/api/v1/jobs/424242/frames", "/api/v1/jobs/424242/events",
        "/api/v1/studies/424242", "/api/v1/studies/x/table", "/api/v1/no-such-thing",
        "/api/v1/jobs/%ff%fe", "/api/v1/%c3%28"}) {
    auto [st, j] = daemon_->get(p);
    EXPECT_EQ(st, 404) << p;
    EXPECT_TRUE(is_problem(j, 404)) << p << " " << j.dump();
  }
  auto [st, j] = daemon_->post("/api/v1/jobs/424242/cancel", "");
  EXPECT_EQ(st, 404);
  EXPECT_TRUE(is_problem(j, 404));
}

TEST_F(BadInput, KnownPathWithAnotherMethodIs405WithAllow) {
  auto cli = daemon_->client();
  struct Case {
    const char* method;
    const char* path;
    const char* allow;
  };
  for (const Case& c :
       {Case{"GET", "/api/v1/jobs/1/cancel", "POST"}, Case{"DELETE", "/api/v1/jobs/1", "GET, HEAD"},
        Case{"PUT", "/api/v1/jobs", "GET, HEAD, POST"},
        Case{"POST", "/api/v1/studies/1/table", "GET, HEAD"}}) {
    httplib::Request req;
    req.method = c.method;
    req.path = c.path;
    auto r = cli.send(req);
    ASSERT_TRUE(r) << c.method << " " << c.path;
    EXPECT_EQ(r->status, 405) << c.method << " " << c.path;
    EXPECT_EQ(r->get_header_value("Allow"), c.allow) << c.method << " " << c.path;
    EXPECT_TRUE(is_problem(json::parse(r->body, nullptr, false), 405)) << r->body;
  }
}

TEST_F(BadInput, BadQueryParametersAre400WithAPointerToTheParameter) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"/api/v1/jobs?page_size=0", "page_size"}, {"/api/v1/jobs?page_size=101", "page_size"},
      {"/api/v1/jobs?page_size=x", "page_size"}, {"/api/v1/jobs?page_token=zz", "page_token"},
      {"/api/v1/jobs?state=sleeping", "state"},  {"/api/v1/studies?page_size=0", "page_size"}};
  for (const auto& [path, name] : cases) {
    auto [st, j] = daemon_->get(path);
    EXPECT_EQ(st, 400) << path;
    ASSERT_TRUE(is_problem(j, 400)) << path;
    ASSERT_TRUE(j.contains("errors") && j["errors"].size() == 1) << j.dump();
    EXPECT_EQ(j["errors"][0].value("pointer", ""), "/" + name) << path;
    EXPECT_EQ(j["errors"][0].value("parameter", ""), name) << path;
  }
}

TEST_F(BadInput, BadIdempotencyKeyIs400WithAPointerToTheHeader) {
  for (const char* path : {"/api/v1/jobs", "/api/v1/calibrations"}) {
    auto [st, j] = daemon_->post(path, R"({"scope": "UTC", "beta_deg": 0, "material": "he2019"})",
                                 {{"Idempotency-Key", std::string(300, 'k')}});
    EXPECT_EQ(st, 400) << path;
    EXPECT_TRUE(has_pointer(j, "/Idempotency-Key")) << j.dump();
  }
}

// `curl -X POST URL` sends neither Content-Length nor a body: the body is empty (RFC 9112 §6.3),
// so the daemon answers at once, as for Content-Length: 0, instead of reading to its timeout.
TEST_F(BadInput, RequestWithoutContentLengthHasAnEmptyBody) {
  auto raw = [](const std::string& method, const std::string& path) {
    return method + " " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n";
  };
  auto [cs, cancel] = daemon_->raw(raw("POST", "/api/v1/jobs/424242/cancel"));
  EXPECT_EQ(cs, 404) << cancel;  // routed: no such job
  auto [js, job] = daemon_->raw(raw("POST", "/api/v1/jobs"));
  EXPECT_EQ(js, 400) << job;  // routed: an empty body is not JSON
  EXPECT_NE(job.find("application/problem+json"), std::string::npos) << job;
  auto [ps, put] = daemon_->raw(raw("PUT", "/api/v1/jobs"));
  EXPECT_EQ(ps, 405) << put;
  EXPECT_NE(put.find("Allow: GET, HEAD, POST"), std::string::npos) << put;
  auto [us, unknown] = daemon_->raw(raw("POST", "/api/v1/nothing"));
  EXPECT_EQ(us, 404) << unknown;
}

TEST_F(BadInput, BinaryGarbageNeverGivesA5xx) {
  std::string garbage;
  unsigned x = 12345;
  for (int i = 0; i < 4096; ++i) {
    x = x * 1103515245u + 12345u;
    garbage.push_back(static_cast<char>(x >> 16));
  }
  for (const char* path : {"/api/v1/jobs", "/api/v1/studies"}) {
    auto [st, j] = daemon_->post(path, garbage);
    EXPECT_GE(st, 400) << path;
    EXPECT_LT(st, 500) << path;
  }
}

// httplib does not apply its payload limit to chunked bodies: the daemon refuses them unread
// (411), whatever their size, and closes the connection, so none is read in full.
TEST_F(BadInput, ChunkedBodyIs411UnreadAndTheConnectionCloses) {
  const std::string head =
      "POST /api/v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n"
      "Transfer-Encoding: chunked\r\n\r\n";
  for (const std::size_t mib : {9u, 40u}) {
    const auto up = daemon_->upload_chunked(head, mib << 20);
    EXPECT_EQ(up.status, 411) << mib << " MiB: " << up.response.substr(0, 300);
    EXPECT_NE(up.response.find("application/problem+json"), std::string::npos) << up.response;
    EXPECT_NE(up.response.find("Connection: close"), std::string::npos) << up.response;
    // 9 MiB may fit in the sockets' buffers; 40 MiB does not.
    if (mib == 40) {
      EXPECT_LT(up.body_sent, mib << 20) << "the body was read in full";
    }
    // Nothing of the body was parsed as a further request.
    EXPECT_EQ(up.response.find("HTTP/1.1 ", 1), std::string::npos) << up.response;
  }
  // A small, valid chunked body is refused too: the cap cannot be checked before reading.
  const std::string body = R"({"scope": "UTC", "beta_deg": 0, "material": "he2019"})";
  char size_line[16];
  std::snprintf(size_line, sizeof size_line, "%zx\r\n", body.size());
  auto [st, text] = daemon_->raw(head + size_line + body + "\r\n0\r\n\r\n");
  EXPECT_EQ(st, 411) << text;
}

// A Content-Length that is not one decimal number is refused unread, and the connection closed
// (RFC 9112 §6.3). Before: "abc" read as 0 (400 "empty body"), then the body was parsed as a
// second request; "-5" waited for the read timeout and gave 413; of "2" and "3" the first won.
TEST_F(BadInput, BadContentLengthIs400UnreadAndTheConnectionCloses) {
  const std::string body = R"({"scope": "UTC", "beta_deg": 0, "material": "he2019"})";
  for (const std::string& header :
       {std::string("Content-Length: abc\r\n"), std::string("Content-Length: -5\r\n"),
        std::string("Content-Length: 1e3\r\n"),
        std::string("Content-Length: 99999999999999999999\r\n"),
        "Content-Length: " + std::to_string(body.size()) + "\r\nContent-Length: 3\r\n"}) {
    auto [st, text] =
        daemon_->raw("POST /api/v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\n" + header + "\r\n" + body);
    EXPECT_EQ(st, 400) << header << text;
    EXPECT_NE(text.find("\"pointer\":\"/Content-Length\""), std::string::npos) << text;
    EXPECT_NE(text.find("Connection: close"), std::string::npos) << text;
    EXPECT_EQ(text.find("HTTP/1.1 ", 1), std::string::npos) << "the body was read as a request";
  }
  // White space around the number, or the same number twice, is one valid length.
  for (const std::string& header :
       {" " + std::to_string(body.size()) + " ",
        std::to_string(body.size()) + "\r\nContent-Length: " + std::to_string(body.size())}) {
    auto [st, text] = daemon_->raw(
        "POST /api/v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: "
        "close\r\nContent-Type: application/json\r\nContent-Length: " +
        header + "\r\n\r\n" + body);
    EXPECT_EQ(st, 202) << header << text;
  }
}

// httplib answers the methods it does not route (TRACE, CONNECT) with a bare 400; on a known
// path they are 405 with Allow, as PUT and DELETE are.
TEST_F(BadInput, UnroutedMethodsOnAKnownPathAre405WithAllow) {
  for (const char* method : {"TRACE", "CONNECT"}) {
    auto [st, text] = daemon_->raw(std::string(method) +
                                   " /api/v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: "
                                   "close\r\n\r\n");
    EXPECT_EQ(st, 405) << method << " " << text;
    EXPECT_NE(text.find("Allow: GET, HEAD, POST"), std::string::npos) << text;
    EXPECT_NE(text.find("application/problem+json"), std::string::npos) << text;
  }
}

// A query parameter given twice with different values took its first value silently
// (?state=queued&state=running listed the queued jobs only): 400 with its pointer, as for a key
// given twice in a body.
TEST_F(BadInput, AQueryParameterGivenTwiceIs400) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"/api/v1/jobs?state=queued&state=running", "state"},
      {"/api/v1/jobs?page_size=1&page_size=2", "page_size"},
      {"/api/v1/jobs?kind=simulation&page_size=5&kind=calibration", "kind"},
      {"/api/v1/studies?page_token=5&page_token=6", "page_token"},
      {"/api/v1/jobs/424242/frames?t_s=0&t_s=1", "t_s"}};
  for (const auto& [path, name] : cases) {
    auto [st, j] = daemon_->get(path);
    EXPECT_EQ(st, 400) << path << " " << j.dump();
    ASSERT_TRUE(is_problem(j, 400)) << path;
    EXPECT_TRUE(has_pointer(j, "/" + name)) << path << " " << j.dump();
  }
  EXPECT_EQ(daemon_->get("/api/v1/jobs?state=queued&page_size=2").first, 200);
  // httplib reads the same name=value pair twice as once: no ambiguity, no error.
  EXPECT_EQ(daemon_->get("/api/v1/jobs?state=queued&state=queued").first, 200);
}

// t_s is a decimal number (strtod also took "0x10", " 1" and "1e0 "), checked before the job's
// frames are looked at: a bad t_s is a 400 whether or not the job has frames yet (before: 409
// until the first frame).
TEST_F(BadInput, FramesTimeIsADecimalNumberCheckedFirst) {
  auto [st, job] = daemon_->post("/api/v1/jobs", R"({"scope": "UTC", "beta_deg": 0,
      "material": "he2019", "end_time_s": 0.05})");
  ASSERT_EQ(st, 202) << job.dump();
  const std::string frames = "/api/v1/jobs/" + job["id"].get<std::string>() + "/frames?t_s=";
  for (const char* bad : {"0x10", "%201", "1%20", "inf", "nan", "1e999", "", "1,5", "--1"}) {
    auto [bs, b] = daemon_->get(frames + bad);
    EXPECT_EQ(bs, 400) << bad << " " << b.dump();
    EXPECT_TRUE(has_pointer(b, "/t_s")) << bad << " " << b.dump();
  }
  ASSERT_EQ(daemon_->wait_terminal(job["id"]).value("state", ""), "succeeded");
  for (const char* good : {"0.01", ".01", "1e-2", "+0.01", "-1", "7"})
    EXPECT_EQ(daemon_->get(frames + good).first, 200) << good;
}

// nlohmann::json stops at a NUL byte outside a string, so `{...}\0garbage` was queued as `{...}`.
TEST_F(BadInput, ANulByteInTheBodyIs400) {
  const std::string body = R"({"scope": "UTC", "beta_deg": 0, "material": "he2019"})";
  expect_rejected("/api/v1/jobs", body + std::string(1, '\0') + "garbage", 400, "");
  expect_rejected("/api/v1/studies", R"({"preset": "he2019-table1"})" + std::string(1, '\0'), 400,
                  "");
  auto [st, j] = daemon_->post("/api/v1/jobs", body + std::string(1, '\0'));
  EXPECT_NE(j.value("detail", "").find("NUL byte"), std::string::npos) << j.dump();
}

// The body is read as JSON whatever its Content-Type, so `curl -d '{...}'` (which sends
// application/x-www-form-urlencoded) works as api.md shows it.
// A POST body is read only as Content-Type: application/json (415 otherwise): the types a web
// page may send cross-site without a preflight are refused (docs/api.md, "Request rules").
TEST_F(BadInput, APostBodyMustBeSentAsJson) {
  const std::string body = R"({"scope": "UTC", "beta_deg": 0, "material": "he2019"})";
  auto cli = daemon_->client();
  for (const char* type : {"application/x-www-form-urlencoded", "text/plain"}) {
    auto r = cli.Post("/api/v1/jobs", body, type);
    ASSERT_TRUE(r) << type;
    EXPECT_EQ(r->status, 415) << type << " " << r->body;
  }
  auto r = cli.Post("/api/v1/jobs", body, "application/json; charset=utf-8");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 202) << r->body;
  auto [st, text] = daemon_->raw(
      "POST /api/v1/jobs HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\nContent-Length: " +
      std::to_string(body.size()) + "\r\n\r\n" + body);
  EXPECT_EQ(st, 415) << text;  // no Content-Type at all
}

// Every error is listed up to 100; beyond, errors_total says how many there were. Before, 600 000
// unknown keys in a 7 MB body gave a 29 MB problem document.
TEST_F(BadInput, AProblemListsAtMostAHundredErrors) {
  std::string body = R"({"scope": "UTC", "beta_deg": 0, "material": "he2019")";
  for (int i = 0; i < 5000; ++i) body += ",\"k" + std::to_string(i) + "\": 1";
  body += "}";
  for (const char* path : {"/api/v1/jobs", "/api/v1/studies", "/api/v1/calibrations"}) {
    auto [st, j] = daemon_->post(path, body);
    EXPECT_EQ(st, 422) << path;
    ASSERT_TRUE(j.contains("errors")) << path;
    EXPECT_EQ(j["errors"].size(), 100u) << path;
    EXPECT_GE(j.value("errors_total", 0), 5000) << path;
  }
  auto [st, few] = daemon_->post("/api/v1/jobs", R"({"scope": "XDC", "beta_deg": 0})");
  EXPECT_EQ(st, 422);
  EXPECT_FALSE(few.contains("errors_total")) << few.dump();
}

// A query parameter the operation does not take is an error, as an unknown body field is: taken
// silently, `frames?t=0.1` would give the last frame and `jobs?pagesize=5` a page of 20. Every
// operation of the OpenAPI document answers 400 naming the parameter; the parameters it
// documents are still taken.
TEST_F(BadInput, AnUnknownQueryParameterIs400OnEveryEndpoint) {
  std::ifstream in(std::string(COLONSIM_SOURCE_DIR) + "/api_schema/openapi.json");
  const json doc = json::parse(in);
  const std::map<std::string, std::string> valid = {
      {"state", "queued"},    {"kind", "simulation"}, {"page_size", "5"}, {"page_token", ""},
      {"t_s", "0.1"},         {"format", "json"},     {"scope", "SDC"},   {"beta_deg", "30"},
      {"material", "he2019"}, {"mesh", "coarse"},     {"study_id", "1"}};
  int checked = 0;
  for (const auto& [templ, item] : doc["paths"].items()) {
    std::string path = "/api/v1" + templ;
    if (const auto at = path.find("{id}"); at != std::string::npos) path.replace(at, 4, "424242");
    for (const auto& [method, op] : item.items()) {
      auto send = [&](const std::string& query) {
        auto c = daemon_->client();
        std::string url = path;
        url += '?';
        url += query;
        auto r = method == "get" ? c.Get(url.c_str()) : c.Post(url.c_str(), "", "application/json");
        return r ? std::make_pair(r->status, json::parse(r->body, nullptr, false))
                 : std::make_pair(0, json());
      };
      auto [st, j] = send("bogus_param=1");
      EXPECT_EQ(st, 400) << method << " " << path << " " << j.dump();
      ASSERT_TRUE(is_problem(j, 400)) << method << " " << path;
      EXPECT_EQ(j["errors"][0].value("pointer", ""), "/bogus_param") << j.dump();
      EXPECT_EQ(j["errors"][0].value("parameter", ""), "bogus_param") << j.dump();
      EXPECT_NE(j["errors"][0].value("message", "").find("is not a query parameter"),
                std::string::npos)
          << j.dump();
      for (const auto& p : op.value("parameters", json::array())) {
        if (p.value("in", "") != "query") continue;
        const std::string name = p["name"];
        ASSERT_TRUE(valid.count(name)) << "no valid value for " << name;
        auto [ps, pj] = send(name + "=" + valid.at(name));
        const bool unknown =
            ps == 400 && pj.dump().find("is not a query parameter") != std::string::npos;
        EXPECT_FALSE(unknown) << method << " " << path << " " << name << " " << pj.dump();
      }
      ++checked;
    }
  }
  EXPECT_GE(checked, 20);
  // The review's two cases, and the root probes.
  for (const auto& [url, name] :
       std::vector<std::pair<std::string, std::string>>{{"/api/v1/jobs/1/frames?t=0.1", "t"},
                                                        {"/api/v1/jobs?pagesize=5", "pagesize"},
                                                        {"/health?verbose=1", "verbose"},
                                                        {"/metrics?x=1", "x"}}) {
    auto [st, j] = daemon_->get(url);
    EXPECT_EQ(st, 400) << url;
    EXPECT_TRUE(has_pointer(j, "/" + name)) << url << " " << j.dump();
  }
  const json frames = daemon_->get("/api/v1/jobs/1/frames?t=0.1").second;
  EXPECT_NE(frames["errors"][0].value("message", "").find("(it takes t_s)"), std::string::npos)
      << frames.dump();
  // An unknown path stays a 404, a known path with another method a 405.
  EXPECT_EQ(daemon_->get("/api/v1/nothing?x=1").first, 404);
  auto r = daemon_->client().Delete("/api/v1/jobs?x=1");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 405);
  // The dashboard's files take any query (cache busting).
  EXPECT_NE(daemon_->get("/?v=2").first, 400);
}

// httplib 0.11.4 does not read the body of a GET or HEAD: it was parsed as the next request on
// the connection. Refused unread with 400 at the header, and the connection closed; a GET with
// Content-Length: 0 is served as usual.
TEST_F(BadInput, AGetOrHeadWithABodyIs400UnreadAndTheConnectionCloses) {
  const std::string second = "GET /api/v1/version HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n";
  for (const char* method : {"GET", "HEAD"}) {
    const std::string head =
        std::string(method) + " /api/v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\n";
    std::string request = head;
    request += "Content-Length: " + std::to_string(second.size()) + "\r\n\r\n";
    request += second;
    auto [st, text] = daemon_->raw(request);
    EXPECT_EQ(st, 400) << method << " " << text;
    EXPECT_NE(text.find("Connection: close"), std::string::npos) << text;
    EXPECT_EQ(text.find("HTTP/1.1 ", 1), std::string::npos) << "the body was read as a request";
    if (std::string(method) == "GET")
      EXPECT_NE(text.find("\"pointer\":\"/Content-Length\""), std::string::npos) << text;
    else
      EXPECT_EQ(text.find('{'), std::string::npos) << "a HEAD answer has no body: " << text;
    auto [ts, chunked] =
        daemon_->raw(head + "Transfer-Encoding: chunked\r\n\r\n" + "5\r\nhello\r\n0\r\n\r\n");
    EXPECT_EQ(ts, 400) << method << " " << chunked;
    EXPECT_EQ(chunked.find("HTTP/1.1 ", 1), std::string::npos) << chunked;
  }
  auto [zs, zero] = daemon_->raw(
      "GET /api/v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\nContent-Length: "
      "0\r\n\r\n");
  EXPECT_EQ(zs, 200) << zero;
}

// A key given twice pointed at "" (the whole body): it points at the key now.
TEST_F(BadInput, ADuplicateKeyPointsAtTheKey) {
  expect_rejected("/api/v1/jobs",
                  R"({"scope": "UTC", "beta_deg": 0, "material": "he2019", "scope": "PDC"})", 400,
                  "/scope");
  expect_rejected("/api/v1/jobs",
                  R"({"scope": "UTC", "beta_deg": 0, "material": "he2019",
                      "colon": {"inner_diameter_mm": 50, "inner_diameter_mm": 40}})",
                  400, "/colon/inner_diameter_mm");
}

// Constants in MPa were queued and "succeeded" against a colon of 0.26 Pa.
TEST_F(BadInput, MaterialConstantsInMpaAre422) {
  auto [st, j] = daemon_->post(
      "/api/v1/jobs",
      R"({"scope": "UTC", "beta_deg": 30, "material": {"c10_pa": 0.00065201, "c01_pa": 0.0428, "c11_pa": 0.2191}})");
  EXPECT_EQ(st, 422) << j.dump();
  ASSERT_TRUE(has_pointer(j, "/material/c10_pa")) << j.dump();
  EXPECT_NE(j.dump().find("look like MPa"), std::string::npos) << j.dump();
}
