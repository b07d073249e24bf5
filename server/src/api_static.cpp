// The dashboard's static files at / and the OpenAPI document.
//
// The files are served from StaticFiles (api_internal.hpp), not from httplib's mount point: a
// mount point reads the file and httplib compresses the body again for every request, which for
// vendor/three/three.module.min.js (692 KB) is 1.2 CPU-s of brotli quality 11 per request (AMD
// EPYC; 2.1-2.6 s wall on a loaded 2-core machine). Here each file's bytes and each of its
// encodings are made once, brotli at quality 5, and served from memory with a strong ETag: the
// first brotli request for that file costs 0.02 CPU-s, later ones about 0.002 CPU-s.
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <system_error>

#include <brotli/encode.h>
#include <spdlog/spdlog.h>

#include "api_internal.hpp"
#include "colonsim/openapi.hpp"

namespace colonsim::server {

namespace api_detail {

namespace {

namespace fs = std::filesystem;

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t") - b + 1);
}

/// The items of a comma-separated header value, trimmed, empty ones dropped.
std::vector<std::string> list_items(const std::string& v) {
  std::vector<std::string> out;
  std::size_t b = 0;
  while (b <= v.size()) {
    const auto e = std::min(v.find(',', b), v.size());
    if (auto item = trim(v.substr(b, e - b)); !item.empty()) out.push_back(std::move(item));
    b = e + 1;
  }
  return out;
}

/// The Content-Type httplib 0.11.4's mount point gave by file extension (its
/// detail::find_content_type), or nullptr.
const char* content_type_of(const fs::path& p) {
  static const std::unordered_map<std::string, const char*> types = {
      {"css", "text/css"},
      {"csv", "text/csv"},
      {"htm", "text/html"},
      {"html", "text/html"},
      {"js", "text/javascript"},
      {"mjs", "text/javascript"},
      {"txt", "text/plain"},
      {"vtt", "text/vtt"},
      {"apng", "image/apng"},
      {"avif", "image/avif"},
      {"bmp", "image/bmp"},
      {"gif", "image/gif"},
      {"png", "image/png"},
      {"svg", "image/svg+xml"},
      {"webp", "image/webp"},
      {"ico", "image/x-icon"},
      {"tif", "image/tiff"},
      {"tiff", "image/tiff"},
      {"jpg", "image/jpeg"},
      {"jpeg", "image/jpeg"},
      {"mp4", "video/mp4"},
      {"mpeg", "video/mpeg"},
      {"webm", "video/webm"},
      {"mp3", "audio/mp3"},
      {"mpga", "audio/mpeg"},
      {"weba", "audio/webm"},
      {"wav", "audio/wave"},
      {"otf", "font/otf"},
      {"ttf", "font/ttf"},
      {"woff", "font/woff"},
      {"woff2", "font/woff2"},
      {"7z", "application/x-7z-compressed"},
      {"atom", "application/atom+xml"},
      {"pdf", "application/pdf"},
      {"json", "application/json"},
      {"rss", "application/rss+xml"},
      {"tar", "application/x-tar"},
      {"xht", "application/xhtml+xml"},
      {"xhtml", "application/xhtml+xml"},
      {"xslt", "application/xslt+xml"},
      {"xml", "application/xml"},
      {"gz", "application/gzip"},
      {"zip", "application/zip"},
      {"wasm", "application/wasm"},
  };
  std::string ext = p.extension().string();
  if (ext.empty()) return nullptr;
  const auto it = types.find(ext.substr(1));
  return it == types.end() ? nullptr : it->second;
}

/// The types httplib 0.11.4 compresses (its detail::can_compress_content_type).
bool compressible(const std::string& type) {
  return (type.rfind("text/", 0) == 0 && type != "text/event-stream") || type == "image/svg+xml" ||
         type == "application/javascript" || type == "application/json" ||
         type == "application/xml" || type == "application/protobuf" ||
         type == "application/xhtml+xml";
}

/// FNV-1a, 64 bits: the ETag's digest of a file's bytes (a cache validator, not a security
/// measure).
std::string fnv1a_hex(const std::string& s) {
  std::uint64_t h = 14695981039346656037ull;
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ull;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

/// Clamps every range of `req` (httplib's parse of its Range header) to `size` bytes, as RFC 9110
/// §14.1.2 reads a last position at or past the end ("up to the end"); false when one is
/// unsatisfiable (its first byte at or past the end, or first > last). httplib 0.11.4 neither
/// checks nor clamps the ranges it applies to a content provider (`bytes=0-99999999` would read
/// past the end), so the clamped values are written back into the request.
bool clamp_ranges(httplib::Request& req, std::size_t size) {
  const auto n = static_cast<long long>(size);
  for (auto& [from, to] : req.ranges) {
    long long first = from, last = to;
    if (first == -1 && last == -1) continue;
    if (first == -1) {  // a suffix: the last `to` bytes
      if (last <= 0) return false;
      first = std::max(0LL, n - last);
      last = n - 1;
    }
    if (last == -1 || last >= n) last = n - 1;
    if (first < 0 || first >= n || first > last) return false;
    from = first;
    to = last;
  }
  return true;
}

/// Brotli quality of the served encodings. httplib's own compressor uses 11, which for
/// vendor/three/three.module.min.js (692 KB) takes 1.18 CPU-s for 139 117 bytes; 5 takes
/// 0.023 CPU-s for 158 058 bytes (AMD EPYC, one run of each). On the shared 2-core machine a
/// first request waited 48 s wall at quality 11 (load average 9.7) and 0.7 s at 5 (load average
/// 8.3); 14 % more bytes cost nothing on a local link.
constexpr int kBrotliQuality = 5;

/// `raw` encoded as `enc`; nullptr when the compressor fails (the file is then sent as it is).
StaticFiles::Body encode(const std::string& raw, StaticFiles::Encoding enc) {
  auto out = std::make_shared<std::string>();
  if (enc == StaticFiles::Encoding::br) {
    out->resize(BrotliEncoderMaxCompressedSize(raw.size()));
    std::size_t n = out->size();
    if (out->empty() ||
        BrotliEncoderCompress(kBrotliQuality, BROTLI_DEFAULT_WINDOW, BROTLI_MODE_TEXT, raw.size(),
                              reinterpret_cast<const std::uint8_t*>(raw.data()), &n,
                              reinterpret_cast<std::uint8_t*>(out->data())) != BROTLI_TRUE)
      return nullptr;
    out->resize(n);
    return out;
  }
  httplib::detail::gzip_compressor gz;  // zlib's default level, 6
  const bool ok = gz.compress(raw.data(), raw.size(), true, [&](const char* p, std::size_t n) {
    out->append(p, n);
    return true;
  });
  return ok ? out : nullptr;
}

}  // namespace

StaticFiles::Encoding StaticFiles::choose_encoding(const std::string& accept_encoding) {
  double br = -1, gzip = -1, any = -1;  // q of each coding; -1: not named
  for (const auto& item : list_items(accept_encoding)) {
    const auto semi = item.find(';');
    const std::string coding = lower(trim(item.substr(0, semi)));
    double q = 1.0;
    if (semi != std::string::npos) {
      const std::string params = lower(item.substr(semi + 1));
      if (const auto at = params.find("q="); at != std::string::npos)
        q = std::strtod(params.c_str() + at + 2, nullptr);
    }
    if (coding == "br") br = q;
    if (coding == "gzip" || coding == "x-gzip") gzip = q;
    if (coding == "*") any = q;
  }
  if (br < 0) br = any;
  if (gzip < 0) gzip = any;
  if (br > 0 && br >= gzip) return Encoding::br;
  if (gzip > 0) return Encoding::gzip;
  return Encoding::identity;
}

bool StaticFiles::etag_matches(const std::string& if_none_match, const std::string& etag) {
  for (auto tag : list_items(if_none_match)) {
    if (tag == "*") return true;
    if (tag.rfind("W/", 0) == 0) tag.erase(0, 2);  // If-None-Match compares weakly
    if (tag == etag) return true;
  }
  return false;
}

std::optional<std::filesystem::path> StaticFiles::resolve(const std::string& url_path) const {
  if (root_.empty() || url_path.empty() || url_path.front() != '/') return std::nullopt;
  fs::path p = root_;
  std::size_t b = 1;
  while (b < url_path.size()) {
    const auto e = std::min(url_path.find('/', b), url_path.size());
    const std::string seg = url_path.substr(b, e - b);
    b = e + 1;
    if (seg.empty() || seg == ".") continue;
    // No segment leaves the directory (the path is already percent-decoded: "%2e%2e" is "..").
    if (seg == ".." || seg.find('\\') != std::string::npos || seg.find('\0') != std::string::npos)
      return std::nullopt;
    p /= seg;
  }
  if (url_path.back() == '/') p /= "index.html";
  return p;
}

std::optional<StaticFiles::Reply> StaticFiles::get(const std::string& url_path, Encoding enc) {
  const auto path = resolve(url_path);
  if (!path) return std::nullopt;
  std::error_code ec;
  if (!fs::is_regular_file(*path, ec)) return std::nullopt;
  const auto mtime = fs::last_write_time(*path, ec);
  if (ec) return std::nullopt;
  const auto size = fs::file_size(*path, ec);
  if (ec) return std::nullopt;

  Reply reply;
  const char* type = content_type_of(*path);
  // httplib sends a file of unknown type as text/plain, uncompressed.
  reply.content_type = type ? type : "text/plain";
  reply.compressible = type && compressible(type);
  if (!reply.compressible) enc = Encoding::identity;
  if (size > max_file_bytes_) {
    reply.path = *path;
    reply.size = size;
    return reply;
  }

  const std::string key = path->string();
  std::shared_ptr<Entry> entry;
  {
    std::lock_guard lock(mu_);
    if (const auto it = map_.find(key);
        it != map_.end() && it->second->mtime == mtime && it->second->size == size) {
      entry = it->second;
      entry->last_use = ++tick_;
    }
  }
  if (!entry) {
    auto raw = std::make_shared<std::string>();
    {
      std::ifstream in(*path, std::ios::binary);
      if (!in) return std::nullopt;
      raw->assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
      if (in.bad()) return std::nullopt;
    }
    entry = std::make_shared<Entry>();
    entry->mtime = mtime;
    entry->size = size;
    entry->digest = fnv1a_hex(*raw);
    entry->raw = std::move(raw);
    // A file that changed while it was read is served as read and not kept.
    if (entry->raw->size() == size) {
      std::lock_guard lock(mu_);
      const auto it = map_.find(key);
      if (it != map_.end() && it->second->mtime == mtime && it->second->size == size) {
        entry = it->second;  // a concurrent request read it first: share its encodings
      } else {
        if (it != map_.end()) bytes_ -= it->second->bytes;
        entry->bytes = entry->raw->size();
        bytes_ += entry->bytes;
        map_[key] = entry;
        evict_locked(key);
      }
      entry->last_use = ++tick_;
    }
  }

  reply.body = entry->raw;
  reply.etag = "\"" + entry->digest + "\"";
  if (enc == Encoding::identity) return reply;

  const int slot = enc == Encoding::br ? 0 : 1;
  std::shared_future<Body> f;
  std::promise<Body> p;
  bool mine = false;
  {
    std::lock_guard lock(mu_);
    if (entry->encoded[slot].valid()) {
      f = entry->encoded[slot];
    } else {
      f = entry->encoded[slot] = p.get_future().share();
      mine = true;
    }
  }
  if (mine) {
    // Concurrent requests for the same encoding wait for this one instead of compressing too.
    Body b;
    try {
      b = encode(*entry->raw, enc);
    } catch (const std::exception& e) {  // bad_alloc: this file is then sent as it is
      spdlog::warn("static file {}: cannot encode: {}", guard::escape_log(key), e.what());
    }
    p.set_value(b);
    std::lock_guard lock(mu_);
    if (b) {
      entry->bytes += b->size();
      if (const auto it = map_.find(key); it != map_.end() && it->second == entry) {
        bytes_ += b->size();
        evict_locked(key);
      }
    }
  }
  if (Body b = f.get()) {
    reply.body = std::move(b);
    reply.encoding = enc == Encoding::br ? "br" : "gzip";
    reply.etag = "\"" + entry->digest + (enc == Encoding::br ? "-br" : "-gz") + "\"";
  }
  return reply;
}

void StaticFiles::evict_locked(const std::string& keep) {
  while (bytes_ > budget_bytes_ && map_.size() > 1) {
    auto victim = map_.end();
    for (auto it = map_.begin(); it != map_.end(); ++it)
      if (it->first != keep &&
          (victim == map_.end() || it->second->last_use < victim->second->last_use))
        victim = it;
    if (victim == map_.end()) break;
    bytes_ -= victim->second->bytes;
    map_.erase(victim);
  }
}

}  // namespace api_detail

void ApiServer::Impl::mount_static() {
  if (cfg.static_dir.empty() || !std::filesystem::is_directory(cfg.static_dir)) return;
  statics = std::make_unique<StaticFiles>(cfg.static_dir);
  // Registered after every API route: httplib tries GET handlers in order, so this one sees only
  // the paths no API route serves. It is not in `routes`: a static path takes any query
  // parameter (cache busting), and a POST to it is a 404, not a 405.
  http.Get(R"(/.*)",
           [this](const httplib::Request& req, httplib::Response& res) { static_file(req, res); });
}

void ApiServer::Impl::static_file(const httplib::Request& req, httplib::Response& res) {
  const auto enc = StaticFiles::choose_encoding(req.get_header_value("Accept-Encoding"));
  auto reply = statics->get(req.path, enc);
  if (!reply) {
    res.status = 404;  // the error handler writes the problem body
    return;
  }
  if (reply->compressible) res.set_header("Vary", "Accept-Encoding");
  std::shared_ptr<std::ifstream> in;  // a file too large to keep, read as it is sent
  if (!reply->path.empty()) {
    in = std::make_shared<std::ifstream>(reply->path, std::ios::binary);
    if (!*in) {
      res.status = 404;
      return;
    }
  } else {
    // Stored by the browser, revalidated before each use: a changed file is seen at once.
    res.set_header("ETag", reply->etag);
    res.set_header("Cache-Control", "no-cache");
    if (req.has_header("If-None-Match") &&
        StaticFiles::etag_matches(req.get_header_value("If-None-Match"), reply->etag)) {
      res.status = 304;  // no body; the post-routing handler drops httplib's Content-Length: 0
      return;
    }
    if (!reply->encoding.empty()) res.set_header("Content-Encoding", reply->encoding);
  }
  const std::size_t size = in ? static_cast<std::size_t>(reply->size) : reply->body->size();
  // httplib hands handlers a const Request but applies req.ranges to the response after them;
  // the object itself is not const (httplib::Server::process_request owns it).
  auto& mutable_req = const_cast<httplib::Request&>(req);
  if (!clamp_ranges(mutable_req, size)) {
    // Cleared, or httplib would apply the range to the problem body and add a second
    // Content-Range of its own.
    mutable_req.ranges.clear();
    res.set_header("Content-Range", "bytes */" + std::to_string(size));
    res.status = 416;
    return;
  }
  res.status = req.ranges.empty() ? 200 : 206;
  if (size == 0) {
    res.set_header("Content-Type", reply->content_type);
    return;
  }
  // A content provider, not res.body: httplib compresses a body again, never a provider's bytes.
  // Ranges (206) apply to the bytes sent, i.e. to the encoded representation (RFC 9110 §14.1.2).
  if (in) {
    res.set_content_provider(size, reply->content_type,
                             [in](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
                               char buf[64 * 1024];
                               in->seekg(static_cast<std::streamoff>(offset));
                               in->read(buf,
                                        static_cast<std::streamsize>(std::min(length, sizeof buf)));
                               const auto n = in->gcount();
                               return n > 0 && sink.write(buf, static_cast<std::size_t>(n));
                             });
  } else {
    res.set_content_provider(
        size, reply->content_type,
        [body = reply->body](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
          if (offset >= body->size()) return false;
          return sink.write(body->data() + offset, std::min(length, body->size() - offset));
        });
  }
}

void ApiServer::Impl::openapi(const httplib::Request&, httplib::Response& res) {
  res.set_content(kOpenApiJson, kJson);
}

}  // namespace colonsim::server
