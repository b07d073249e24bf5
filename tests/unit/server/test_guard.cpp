// The request-hardening rules of guard.hpp: loopback, Host, Origin, Content-Type, log escaping.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "guard.hpp"

using namespace colonsim::server::guard;

TEST(Guard, LoopbackIsTheParsedAddressNotAPrefix) {
  for (const char* h :
       {"127.0.0.1", "127.1.2.3", "::1", "[::1]", "::ffff:127.0.0.1", "localhost", "LocalHost"})
    EXPECT_TRUE(is_loopback_host(h)) << h;
  for (const char* h : {"127.evil.invalid", "127.0.0.1.evil.invalid", "0.0.0.0", "::", "128.0.0.1",
                        "10.0.0.1", "localhost.evil.invalid", "", "127.0.0.256"})
    EXPECT_FALSE(is_loopback_host(h)) << h;
}

TEST(Guard, HostMustBeLoopbackOrAllowed) {
  const std::vector<std::string> none, lan = {"colonsim.lan"};
  EXPECT_TRUE(host_allowed("127.0.0.1:8080", none));
  EXPECT_TRUE(host_allowed("localhost:8080", none));
  EXPECT_TRUE(host_allowed("[::1]:8080", none));
  EXPECT_TRUE(host_allowed("", none));  // no Host header: no browser, no rebinding
  EXPECT_FALSE(host_allowed("evil.example:8080", none));
  EXPECT_FALSE(host_allowed("127.evil.invalid:8080", none));
  EXPECT_FALSE(host_allowed("[::1", none));
  EXPECT_TRUE(host_allowed("Colonsim.LAN:8080", lan));
  EXPECT_FALSE(host_allowed("colonsim.lan.evil.example", lan));
}

TEST(Guard, OriginMustBeTheDaemonsOwnOrTheCorsOrigin) {
  EXPECT_TRUE(origin_allowed("http://127.0.0.1:8080", "127.0.0.1:8080", ""));
  EXPECT_TRUE(origin_allowed("http://LOCALHOST:8080", "localhost:8080", ""));
  EXPECT_FALSE(origin_allowed("https://evil.example", "127.0.0.1:8080", ""));
  EXPECT_FALSE(origin_allowed("http://127.0.0.1:9999", "127.0.0.1:8080", ""));
  EXPECT_FALSE(origin_allowed("null", "127.0.0.1:8080", ""));
  EXPECT_TRUE(origin_allowed("https://app.example", "127.0.0.1:8080", "https://app.example"));
  EXPECT_FALSE(origin_allowed("https://evil.example", "127.0.0.1:8080", "https://app.example"));
}

TEST(Guard, ContentTypeMustBeJson) {
  EXPECT_TRUE(is_json_content_type("application/json"));
  EXPECT_TRUE(is_json_content_type("Application/JSON; charset=utf-8"));
  EXPECT_FALSE(is_json_content_type("text/plain"));
  EXPECT_FALSE(is_json_content_type("application/x-www-form-urlencoded"));
  EXPECT_FALSE(is_json_content_type("multipart/form-data; boundary=x"));
  EXPECT_FALSE(is_json_content_type("application/jsonp"));
  EXPECT_FALSE(is_json_content_type(""));
}

TEST(Guard, LoggedFieldsCannotEndALineOrAJsonString) {
  const std::string forged = "/x\"}\n{\"level\":\"error\",\"msg\":\"forged\\\x01\x7f\xff";
  const std::string e = escape_log(forged);
  EXPECT_EQ(e.find('\n'), std::string::npos);
  // As the msg of a JSON record, it parses and gives the original text back (the invalid byte
  // 0xff as U+00FF).
  const auto j = nlohmann::json::parse("{\"msg\":\"" + e + "\"}");
  std::string want = forged;
  want.replace(want.size() - 1, 1, "\xc3\xbf");
  EXPECT_EQ(j["msg"].get<std::string>(), want);
  EXPECT_EQ(escape_log("/api/v1/jobs/12 ü"), "/api/v1/jobs/12 ü");
}
