// The dashboard's static files: each encoding is made once and served from memory (identical
// bytes on every request), decodes to the file, carries a strong ETag with Cache-Control: no-cache,
// answers 304 to a matching If-None-Match, follows an edited file, and an unknown path is a 404.
#include <chrono>
#include <iostream>

#include "integration/daemon.hpp"

using namespace colonsim::testing;

namespace {

std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// `body` decoded from Content-Encoding `encoding` ("" when it is not encoded); "<failed>" when
/// it does not decode.
std::string decode(const std::string& body, const std::string& encoding) {
  std::unique_ptr<httplib::detail::decompressor> d;
  if (encoding == "br")
    d = std::make_unique<httplib::detail::brotli_decompressor>();
  else if (encoding == "gzip")
    d = std::make_unique<httplib::detail::gzip_decompressor>();
  else
    return body;
  std::string out;
  const bool ok =
      d->is_valid() && d->decompress(body.data(), body.size(), [&](const char* p, std::size_t n) {
        out.append(p, n);
        return true;
      });
  return ok ? out : "<failed>";
}

struct Fetched {
  int status = 0;
  std::string body, etag, encoding, cache_control, vary, content_type;
  double ms = 0.0;
};

/// GET `path` with `headers`, the body as sent (not decoded by the client).
Fetched fetch(const Daemon& d, const std::string& path, const httplib::Headers& headers) {
  auto c = d.client();
  c.set_decompress(false);
  c.set_read_timeout(60, 0);
  const auto t0 = std::chrono::steady_clock::now();
  auto r = c.Get(path.c_str(), headers);
  Fetched f;
  f.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (!r) return f;
  f.status = r->status;
  f.body = r->body;
  f.etag = r->get_header_value("ETag");
  f.encoding = r->get_header_value("Content-Encoding");
  f.cache_control = r->get_header_value("Cache-Control");
  f.content_type = r->get_header_value("Content-Type");
  for (std::size_t i = 0; i < r->get_header_value_count("Vary"); ++i)
    f.vary += r->get_header_value("Vary", i) + ",";
  return f;
}

/// A GET with If-None-Match over a raw connection: httplib 0.11.4's client reads a 304 that has
/// no Content-Length (RFC 9110 §8.6) until the connection closes.
std::pair<int, std::string> conditional_get(const Daemon& d, const std::string& path,
                                            const std::string& accept_encoding,
                                            const std::string& if_none_match) {
  return d.raw("GET " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n" +
               "Accept-Encoding: " + accept_encoding + "\r\nIf-None-Match: " + if_none_match +
               "\r\n\r\n");
}

const std::string kThree = "/vendor/three/three.module.min.js";

}  // namespace

TEST(StaticFiles, EncodedOnceServedIdenticallyWithEtagAnd304) {
  const fs::path dir = make_temp_dir("static-cache");
  const fs::path www = fs::path(COLONSIM_SOURCE_DIR) / "web_static";
  const std::string file = read_file(www / "vendor/three/three.module.min.js");
  ASSERT_GT(file.size(), 100000u);
  Daemon d(dir, {"--fake-runner", "--static-dir", www.string()});
  ASSERT_TRUE(d.start()) << d.log();

  std::vector<std::string> etags;
  for (const std::string enc : {"br", "gzip"}) {
    const Fetched a = fetch(d, kThree, {{"Accept-Encoding", enc}});
    const Fetched b = fetch(d, kThree, {{"Accept-Encoding", enc}});
    std::cout << enc << ": first request " << a.ms << " ms, second " << b.ms << " ms ("
              << a.body.size() << " bytes)\n";
    ASSERT_EQ(a.status, 200) << enc;
    ASSERT_EQ(b.status, 200) << enc;
    EXPECT_EQ(a.encoding, enc);
    EXPECT_EQ(a.content_type, "text/javascript");
    EXPECT_LT(a.body.size(), file.size() / 2) << enc;  // compressed
    EXPECT_EQ(a.body, b.body) << enc << ": the second request got other bytes";
    EXPECT_TRUE(decode(a.body, enc) == file) << enc << ": the body does not decode to the file";
    // Strong (no W/), quoted, the same on both requests.
    ASSERT_GE(a.etag.size(), 3u) << enc;
    EXPECT_EQ(a.etag.front(), '"') << a.etag;
    EXPECT_EQ(a.etag.back(), '"') << a.etag;
    EXPECT_EQ(a.etag, b.etag);
    EXPECT_EQ(a.cache_control, "no-cache");
    EXPECT_NE(a.vary.find("Accept-Encoding"), std::string::npos) << a.vary;
    etags.push_back(a.etag);

    const auto [st, text] = conditional_get(d, kThree, enc, a.etag);
    EXPECT_EQ(st, 304) << text.substr(0, 300);
    const auto head_end = text.find("\r\n\r\n");
    ASSERT_NE(head_end, std::string::npos);
    EXPECT_EQ(head_end + 4, text.size()) << "a 304 has no body";
    EXPECT_NE(text.find("ETag: " + a.etag), std::string::npos) << text;
    EXPECT_EQ(text.find("Content-Length"), std::string::npos) << text;
    // One of several tags, and a weak form of it, match too; another tag does not.
    EXPECT_EQ(conditional_get(d, kThree, enc, "\"x\", W/" + a.etag).first, 304);
    EXPECT_EQ(conditional_get(d, kThree, enc, "\"0000\"").first, 200);
  }
  // One tag per representation: br, gzip and the bytes as they are.
  const Fetched plain = fetch(d, kThree, {});
  ASSERT_EQ(plain.status, 200);
  EXPECT_EQ(plain.encoding, "");
  EXPECT_TRUE(plain.body == file);
  etags.push_back(plain.etag);
  EXPECT_NE(etags[0], etags[1]);
  EXPECT_NE(etags[0], etags[2]);
  EXPECT_NE(etags[1], etags[2]);
  // The br tag does not validate the gzip representation.
  EXPECT_EQ(conditional_get(d, kThree, "gzip", etags[0]).first, 200);
  // q=0 refuses a coding.
  EXPECT_EQ(fetch(d, kThree, {{"Accept-Encoding", "br;q=0, gzip"}}).encoding, "gzip");
  EXPECT_EQ(fetch(d, kThree, {{"Accept-Encoding", "identity"}}).encoding, "");

  // HEAD: the headers of the GET, no body.
  auto c = d.client();
  auto h = c.Head(kThree.c_str(), {{"Accept-Encoding", "br"}});
  ASSERT_TRUE(h);
  EXPECT_EQ(h->status, 200);
  EXPECT_EQ(h->get_header_value("ETag"), etags[0]);
  EXPECT_EQ(h->get_header_value("Content-Encoding"), "br");

  // A range of the file as it is, and of its brotli bytes; a range that starts past the end is
  // a 416 with a problem body (the bytes beyond the body are never read).
  const Fetched part = fetch(d, kThree, {{"Range", "bytes=0-9"}});
  EXPECT_EQ(part.status, 206);
  EXPECT_EQ(part.body, file.substr(0, 10));
  const Fetched br_all = fetch(d, kThree, {{"Accept-Encoding", "br"}});
  const Fetched br_part = fetch(d, kThree, {{"Accept-Encoding", "br"}, {"Range", "bytes=-16"}});
  EXPECT_EQ(br_part.status, 206);
  EXPECT_EQ(br_part.encoding, "br");
  EXPECT_EQ(br_part.body, br_all.body.substr(br_all.body.size() - 16));
  for (const char* range : {"bytes=99999999-", "bytes=10-5"}) {
    const Fetched bad = fetch(d, kThree, {{"Accept-Encoding", "br"}, {"Range", range}});
    EXPECT_EQ(bad.status, 416) << range;
    EXPECT_TRUE(is_problem(json::parse(bad.body, nullptr, false), 416))
        << range << ": " << bad.body;
  }
  // A last position past the end means "to the end" (RFC 9110 §14.1.2): the whole body, 206.
  const Fetched past = fetch(d, kThree, {{"Range", "bytes=0-99999999"}});
  EXPECT_EQ(past.status, 206);
  EXPECT_EQ(past.body, file);

  // "/" is index.html; an unknown path is a problem+json 404, with or without encodings.
  const Fetched index = fetch(d, "/", {{"Accept-Encoding", "gzip"}});
  EXPECT_EQ(index.status, 200);
  EXPECT_TRUE(decode(index.body, index.encoding) == read_file(www / "index.html"));
  for (const char* missing : {"/no-such-file.js", "/vendor/three/", "/vendor/nothing/x.js"}) {
    const Fetched m = fetch(d, missing, {{"Accept-Encoding", "br"}});
    EXPECT_EQ(m.status, 404) << missing;
    EXPECT_TRUE(is_problem(json::parse(m.body, nullptr, false), 404)) << missing << ": " << m.body;
    EXPECT_EQ(m.etag, "") << missing;
  }
  // The API routes are unaffected: a POST-only route still answers GET with 405.
  EXPECT_EQ(fetch(d, "/api/v1/calibrations/1/predict", {}).status, 405);
  EXPECT_TRUE(d.alive());
  EXPECT_EQ(d.stop(SIGINT), 0);
  fs::remove_all(dir);
}

TEST(StaticFiles, AnEditedFileIsServedAtOnce) {
  const fs::path dir = make_temp_dir("static-edit");
  fs::create_directories(dir / "www");
  std::ofstream(dir / "www" / "index.html") << "<html>dashboard</html>";
  std::string v1(50000, 'a');
  std::ofstream(dir / "www" / "app.js") << v1;
  Daemon d(dir, {"--fake-runner", "--static-dir", (dir / "www").string()});
  ASSERT_TRUE(d.start()) << d.log();
  const Fetched a = fetch(d, "/app.js", {{"Accept-Encoding", "br"}});
  ASSERT_EQ(a.status, 200);
  EXPECT_TRUE(decode(a.body, a.encoding) == v1);

  // New content of the same size, then of another size: a new ETag and the new bytes each time.
  const std::string v2 = std::string(49999, 'a') + "b";
  std::ofstream(dir / "www" / "app.js", std::ios::trunc) << v2;
  fs::last_write_time(dir / "www" / "app.js",
                      fs::last_write_time(dir / "www" / "app.js") + std::chrono::seconds(2));
  const Fetched b = fetch(d, "/app.js", {{"Accept-Encoding", "br"}});
  ASSERT_EQ(b.status, 200);
  EXPECT_TRUE(decode(b.body, b.encoding) == v2);
  EXPECT_NE(a.etag, b.etag);
  EXPECT_EQ(conditional_get(d, "/app.js", "br", a.etag).first, 200);
  EXPECT_EQ(conditional_get(d, "/app.js", "br", b.etag).first, 304);

  const std::string v3 = "export const x = 1;\n";
  std::ofstream(dir / "www" / "app.js", std::ios::trunc) << v3;
  const Fetched c = fetch(d, "/app.js", {{"Accept-Encoding", "gzip"}});
  EXPECT_TRUE(decode(c.body, c.encoding) == v3);
  fs::remove(dir / "www" / "app.js");
  EXPECT_EQ(fetch(d, "/app.js", {{"Accept-Encoding", "gzip"}}).status, 404);
  EXPECT_EQ(d.stop(SIGINT), 0);
  fs::remove_all(dir);
}
