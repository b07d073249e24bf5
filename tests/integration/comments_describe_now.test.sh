#!/usr/bin/env bash
# The test comments, the dashboard's README and the job library's headers say what is true now
# and why; who found what and when is git's history. A numbered reference to a stage of the
# work (the pattern below) is refused, with its file and line; the unnumbered word, as of an
# HTTP or SSE connection, passes. The colonsim binary ($1) is not used.
set -euo pipefail
SRC="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$SRC"
hits="$(grep -rnIiE '\bsessions? [0-9]+' tests web_static/README.md jobs/include \
  --exclude=comments_describe_now.test.sh || true)"
if [ -n "$hits" ]; then
  echo "FAIL: history words (a numbered stage of the work) in comments; say what is true now:" >&2
  echo "$hits" >&2
  exit 1
fi
echo "ok: no numbered history words under tests/, web_static/README.md, jobs/include/"
