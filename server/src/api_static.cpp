// The dashboard's static files at / and the OpenAPI document.
#include <filesystem>

#include <spdlog/spdlog.h>

#include "api_internal.hpp"
#include "colonsim/openapi.hpp"

namespace colonsim::server {

void ApiServer::Impl::mount_static() {
  if (!cfg.static_dir.empty() && std::filesystem::is_directory(cfg.static_dir)) {
    if (!http.set_mount_point("/", cfg.static_dir))
      spdlog::warn("cannot serve static files from {}", cfg.static_dir);
  }
}

void ApiServer::Impl::openapi(const httplib::Request&, httplib::Response& res) {
  res.set_content(kOpenApiJson, kJson);
}

}  // namespace colonsim::server
