#!/usr/bin/env bash
# The test comments, the dashboard's README and the job library's headers say what is true now
# and why; who found what and when is git's history. A reference to a working session
# ("session 14", "since session 9", "sessions 1-9") is refused, with its file and line. Words
# about an HTTP or SSE session are not numbered and pass. The colonsim binary ($1) is not used.
set -euo pipefail
SRC="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$SRC"
hits="$(grep -rnIiE '\bsessions? [0-9]+' tests web_static/README.md jobs/include \
  --exclude=comments_describe_now.test.sh || true)"
if [ -n "$hits" ]; then
  echo "FAIL: history words (a session number) in comments or docs; say what is true now:" >&2
  echo "$hits" >&2
  exit 1
fi
echo "ok: no session numbers under tests/, web_static/README.md, jobs/include/"
