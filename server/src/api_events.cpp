// The SSE streams of GET /jobs/{id}/events and GET /studies/{id}/events: one loop for both.
#include <chrono>
#include <memory>
#include <string>
#include <thread>
#include <utility>

#include "api_internal.hpp"

namespace colonsim::server {

/// An event stream over `poll`: refused with 503 + Retry-After while the daemon stops (5 s) or
/// when cfg.sse_max streams are open in all (2 s, "sse-capacity"). Every cfg.sse_poll_s (the
/// first time at once) the stream calls `poll`: a store error (std::exception) skips the round;
/// no snapshot (the resource is gone) ends the stream; otherwise, when the snapshot's seq is above
/// the last event id sent (Last-Event-ID at first) or it is terminal, it sends the event (id: seq,
/// "progress", or "state" once terminal, after which the stream ends), else a ": keep-alive"
/// comment once 10 s have passed without a write. On shutdown it sends "shutdown" and ends.
void ApiServer::Impl::event_stream(const httplib::Request& req, httplib::Response& res,
                                   std::function<std::optional<SseSnapshot>()> poll) {
  if (shutting_down) return stopping(res);
  if (sse_open.fetch_add(1) >= cfg.sse_max) {
    sse_open.fetch_sub(1);
    res.set_header("Retry-After", "2");
    return problem(res, 503,
                   "too many open event streams (" + std::to_string(cfg.sse_max) + "); retry later",
                   {}, "sse-capacity");
  }
  std::int64_t last_id = -1;
  if (req.has_header("Last-Event-ID")) {
    if (auto v = parse_id(req.get_header_value("Last-Event-ID"))) last_id = *v;
  }
  res.set_header("Cache-Control", "no-cache");
  res.set_header("X-Accel-Buffering", "no");
  struct StreamState {
    std::int64_t last_id;
    Clock::time_point last_write = Clock::now();
    bool first = true;
  };
  auto st = std::make_shared<StreamState>(StreamState{last_id});
  res.set_chunked_content_provider(
      "text/event-stream",
      [this, st, poll = std::move(poll)](std::size_t, httplib::DataSink& sink) {
        if (shutting_down) {
          const std::string bye = "event: shutdown\ndata: {}\n\n";
          sink.write(bye.data(), bye.size());
          sink.done();
          return true;
        }
        if (!st->first) std::this_thread::sleep_for(std::chrono::duration<double>(cfg.sse_poll_s));
        st->first = false;
        std::optional<SseSnapshot> snap;
        json data;
        try {
          snap = poll();
          if (snap && (snap->seq > st->last_id || snap->terminal)) data = snap->data();
        } catch (const std::exception&) {
          return true;  // busy store: try again next round
        }
        if (!snap) {
          sink.done();
          return true;
        }
        if (snap->seq > st->last_id || snap->terminal) {
          const std::string msg = "id: " + std::to_string(snap->seq) +
                                  "\nevent: " + (snap->terminal ? "state" : "progress") +
                                  "\ndata: " + data.dump() + "\n\n";
          if (!sink.write(msg.data(), msg.size())) return false;
          st->last_id = snap->seq;
          st->last_write = Clock::now();
          if (snap->terminal) {
            sink.done();
            return true;
          }
        } else if (std::chrono::duration<double>(Clock::now() - st->last_write).count() > 10.0) {
          const std::string ping = ": keep-alive\n\n";
          if (!sink.write(ping.data(), ping.size())) return false;
          st->last_write = Clock::now();
        }
        return sink.is_writable();
      },
      [this](bool) { sse_open.fetch_sub(1); });
}

}  // namespace colonsim::server
